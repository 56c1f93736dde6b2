"""A client of the Foxglove WebSocket protocol, as the Foxglove app speaks it, for the tests of
the live view (`rlrws.bus.foxglove_live`): written from the protocol's specification
(foxglove/ws-protocol), not with the SDK whose server it checks.

It connects with the protocol's subprotocols, reads the server's `advertise` and `unadvertise`
operations, subscribes to every channel as it is advertised (again when a topic is advertised
anew) and keeps each binary message data (opcode 1: subscription id, log time, payload) by
topic, in a thread of its own until the server closes the connection or `close` is called: a
JSON channel's payload as the JSON it holds, any other's (protobuf) as its bytes."""

from __future__ import annotations

import json
import re
import struct
import threading
import time
from dataclasses import dataclass, field
from typing import Any

from websockets.exceptions import ConnectionClosed
from websockets.sync.client import ClientConnection, connect

SUBPROTOCOLS = ("foxglove.sdk.v1", "foxglove.websocket.v1")
MESSAGE_DATA = 0x01
UNKNOWN_CHANNEL = re.compile(r"unknown channel\D*(\d+)", re.IGNORECASE)
"""The server's status when a subscription names a channel it does not know (yet)."""
MAX_RETRIES = 50
RETRY_S = 0.1


@dataclass
class Received:
    """What a client heard: the server's info, every channel advertised by id (the latest
    advertisement of a topic in `latest`), and the messages of each topic."""

    server_info: dict[str, Any] = field(default_factory=dict)
    channels: dict[int, dict[str, Any]] = field(default_factory=dict)
    latest: dict[str, dict[str, Any]] = field(default_factory=dict)
    messages: dict[str, list[tuple[int, Any]]] = field(default_factory=dict)
    subprotocol: str | None = None

    def schemas(self) -> dict[str, tuple[str, dict[str, Any]]]:
        """Each JSON topic's latest (schemaName, schema) as advertised."""
        return {
            t: (c["schemaName"], json.loads(c["schema"]))
            for t, c in self.latest.items()
            if c["encoding"] == "json"
        }


class FoxgloveClient:
    """A subscriber to everything a Foxglove WebSocket server advertises: it connects in its
    thread, as soon as the server listens, so it may be made before the server is."""

    def __init__(self, url: str, *, connect_within_s: float = 60.0) -> None:
        self.received = Received()
        self._lock = threading.Lock()
        self._subscriptions: dict[int, tuple[str, str, int]] = {}  # id: topic, encoding, channel
        self._retries: dict[int, tuple[int, float]] = {}  # channel id: (tries, when)
        self._next_id = 1
        self._ws: ClientConnection | None = None
        self._connected = threading.Event()
        self._error: BaseException | None = None
        self._thread = threading.Thread(
            target=self._listen, args=(url, connect_within_s), daemon=True
        )
        self._thread.start()

    def connected(self) -> FoxgloveClient:
        """The client once connected (its connection attempt's error, if it gave up)."""
        self._connected.wait()
        if self._error is not None:
            raise self._error
        return self

    def _listen(self, url: str, within_s: float) -> None:
        """Connect as soon as the server listens (it starts with the run's recorder), then
        read until the connection ends."""
        deadline = time.monotonic() + within_s
        while True:
            try:
                ws = connect(url, subprotocols=list(SUBPROTOCOLS), open_timeout=5)
                break
            except OSError as err:  # not listening yet
                if time.monotonic() > deadline:
                    self._fail(err)
                    return
                time.sleep(0.02)
            except Exception as err:  # a handshake refused: no Foxglove server there
                self._fail(err)
                return
        with ws:
            self._ws = ws
            self.received.subprotocol = ws.subprotocol
            self._connected.set()
            try:
                for frame in ws:
                    if isinstance(frame, bytes):
                        self._on_data(frame)
                    else:
                        self._on_op(json.loads(frame))
            except ConnectionClosed:
                pass

    def _fail(self, err: BaseException) -> None:
        self._error = err
        self._connected.set()

    def _on_op(self, op: dict[str, Any]) -> None:
        with self._lock:
            if op["op"] == "serverInfo":
                self.received.server_info = op
            elif op["op"] == "status":
                unknown = UNKNOWN_CHANNEL.search(str(op.get("message", "")))
                if unknown:
                    self._subscribe_again(int(unknown.group(1)))
            elif op["op"] == "advertise":
                subscribe = []
                for channel in op["channels"]:
                    self.received.channels[channel["id"]] = channel
                    self.received.latest[channel["topic"]] = channel
                    sub_id = self._next_id
                    self._next_id += 1
                    self._subscriptions[sub_id] = (
                        channel["topic"],
                        channel["encoding"],
                        channel["id"],
                    )
                    subscribe.append({"id": sub_id, "channelId": channel["id"]})
                assert self._ws is not None
                self._ws.send(json.dumps({"op": "subscribe", "subscriptions": subscribe}))

    def _subscribe_again(self, channel_id: int) -> None:
        """Subscribe again to a channel the server did not take a subscription to (at most
        every `RETRY_S`, `MAX_RETRIES` times): the SDK can advertise a channel created while a
        client is connected before that client's session takes subscriptions to it."""
        ids = [sub for sub, (_t, _e, ch) in self._subscriptions.items() if ch == channel_id]
        tries, last_s = self._retries.get(channel_id, (0, 0.0))
        now_s = time.monotonic()
        if ids and tries < MAX_RETRIES and now_s - last_s >= RETRY_S:
            self._retries[channel_id] = (tries + 1, now_s)
            assert self._ws is not None
            sub = [{"id": ids[-1], "channelId": channel_id}]
            self._ws.send(json.dumps({"op": "subscribe", "subscriptions": sub}))

    def subscribe_unheard(self) -> None:
        """Subscribe again to every advertised channel that has sent nothing yet: the SDK
        logs "attempted to subscribe to unknown channel" and sends the client nothing when a
        subscription comes before its session knows a channel just created."""
        with self._lock:
            heard = set(self.received.messages)
            for channel in list(self.received.channels.values()):
                if channel["topic"] not in heard:
                    self._subscribe_again(channel["id"])

    def _on_data(self, frame: bytes) -> None:
        if frame[0] != MESSAGE_DATA:
            return
        sub_id, log_ns = struct.unpack_from("<IQ", frame, 1)
        with self._lock:
            topic, encoding, _channel = self._subscriptions[sub_id]
            payload = json.loads(frame[13:]) if encoding == "json" else bytes(frame[13:])
            self.received.messages.setdefault(topic, []).append((log_ns, payload))

    def wait_closed(self, within_s: float = 120.0) -> Received:
        """What was heard once the server has closed the connection."""
        self._thread.join(within_s)
        assert not self._thread.is_alive(), "the server never closed the connection"
        return self.received

    def close(self) -> Received:
        """Close the connection; what was heard."""
        if self._ws is not None:
            self._ws.close()
        self._thread.join(10)
        return self.received
