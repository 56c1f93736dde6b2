"""CAN frames over Zenoh: a python-can interface plugin and the frame codec.

Each sample on `rlrws/<run_id>/can/<channel>` is one CAN frame with the usual envelope in its
attachment. The plugin is registered as the python-can interface `zenoh` (entry point group
`can.interface`), so any python-can tool works on the rig's vehicle network::

    bus = can.Bus(interface="zenoh", channel="vehicle",
                  endpoint="tcp/127.0.0.1:7447", run_id="RUN")

    python -m can.logger -i zenoh -c vehicle \\
        --bus-kwargs endpoint=tcp/127.0.0.1:7447 run_id=RUN -f vehicle.log

    python -m can.viewer -i zenoh -c vehicle --bus-kwargs endpoint=tcp/127.0.0.1:7447 run_id=RUN

Bus keyword arguments: `endpoint` (the hub, loopback only; default tcp/127.0.0.1:7447),
`run_id` (default "default"), `name` (publisher name in the envelope; default
`can-<pid>-<n>`), `receive_own_messages` (default False), `epoch_unix_s` (the clock of the
envelope's created_s: Unix time minus this; default 0), `connect_timeout_s` (default 10),
`credentials_file` (the bus's credentials against a hub with access control,
`rlrws.bus.access`; the name is then the file's user, and a received frame whose envelope
names a publisher the hub does not let put on the channel is dropped and counted in
`impostor`).
With python-can 4.6 they must go through `--bus-kwargs KEY=VALUE ...` (no spaces in a value):
the logger hands other `--key=value` arguments to its log writer, not to the bus. Without a
reachable hub the bus retries for `connect_timeout_s`, then fails naming the endpoint.

The bus carries classic and FD frames (`protocol` is `CAN_FD`). `send()` refuses with
`can.CanOperationError` a frame that `can.Message`'s checks reject, which every receiver would
drop. The constructor returns once the bus is matched with every plugin bus already open on the
channel (a handshake on `can/<channel>/@ready`, bounded by `connect_timeout_s`), so frames sent
right after opening are not lost.

Received messages carry `timestamp` = wall time of reception, as a hardware interface would,
and the channel as passed to the bus; its own frames (`receive_own_messages`) have
`is_rx=False`, as on python-can's interfaces.

A lockstep node does not use the plugin: it subscribes to `can/<channel>` like any key (so the
barrier counts the frames) and turns each payload into a `can.Message` with
`can_message_from_payload`, whose timestamp is the delivery time on the node's clock.

Frame layout (little endian): version u8 = 1, flags u8 (bit 0 extended id, 1 remote, 2 error,
3 FD, 4 bitrate switch, 5 error state indicator), arbitration id u32, dlc u8, sender timestamp
f64, then the data bytes.
"""

from __future__ import annotations

import itertools
import logging
import os
import queue
import struct
import time
from typing import Any

import can
import zenoh

from rlrws.bus import envelope as env_codec
from rlrws.bus import keys
from rlrws.bus.access import Writers
from rlrws.bus.config import DEFAULT_PORT, BusSettings, open_session
from rlrws.bus.envelope import Envelope, EnvelopeError
from rlrws.bus.rejects import LogLimiter

log = logging.getLogger(__name__)

_VERSION = 1
_HEAD = struct.Struct("<BBIBd")
_FLAGS = (
    "is_extended_id",
    "is_remote_frame",
    "is_error_frame",
    "is_fd",
    "bitrate_switch",
    "error_state_indicator",
)
_names = itertools.count()


class CanFrameError(ValueError):
    """A payload that is not a valid encoded CAN frame."""


def encode_can_frame(msg: can.Message) -> bytes:
    """The payload of one CAN frame on a `can/<channel>` key."""
    flags = 0
    for bit, attr in enumerate(_FLAGS):
        if getattr(msg, attr):
            flags |= 1 << bit
    head = _HEAD.pack(_VERSION, flags, msg.arbitration_id, msg.dlc, msg.timestamp)
    return head + bytes(msg.data)


def decode_can_frame(payload: bytes) -> can.Message:
    """Parse a frame payload (timestamp = the sender's); CanFrameError naming the defect."""
    if len(payload) < _HEAD.size:
        raise CanFrameError(f"CAN frame of {len(payload)} bytes is shorter than {_HEAD.size}")
    version, flags, arbitration_id, dlc, timestamp = _HEAD.unpack_from(payload)
    if version != _VERSION:
        raise CanFrameError(f"CAN frame version {version} is not {_VERSION}")
    if flags >> len(_FLAGS):
        raise CanFrameError(f"CAN frame has unknown flag bits {flags:#04x}")
    attrs = {attr: bool(flags >> bit & 1) for bit, attr in enumerate(_FLAGS)}
    data = payload[_HEAD.size :]
    try:
        return can.Message(
            timestamp=timestamp,
            arbitration_id=arbitration_id,
            dlc=dlc,
            data=None if attrs["is_remote_frame"] and not data else data,
            check=True,
            **attrs,
        )
    except (ValueError, TypeError) as err:
        raise CanFrameError(f"invalid CAN frame: {err}") from None


def can_message_from_payload(payload: bytes, meta: Envelope, channel: str = "") -> can.Message:
    """A `can.Message` for a node handler: timestamp is the delivery time on the node's clock."""
    msg = decode_can_frame(payload)
    msg.timestamp = meta.deliver_at_s
    msg.is_rx = True
    msg.channel = channel or meta.key.removeprefix("can/")
    return msg


class ZenohCanBus(can.BusABC):
    """python-can bus whose channel is the key `rlrws/<run_id>/can/<channel>`.

    The constructor returns once the bus is matched with every plugin bus already open on the
    channel (see `_handshake`), so a frame sent right after opening reaches all of them.
    """

    def __init__(
        self,
        channel: Any,
        can_filters: can.typechecking.CanFilters | None = None,
        endpoint: str = f"tcp/127.0.0.1:{DEFAULT_PORT}",
        run_id: Any = "default",
        name: str | None = None,
        receive_own_messages: bool = False,
        epoch_unix_s: float = 0.0,
        connect_timeout_s: float = 10.0,
        credentials_file: str | None = None,
        **kwargs: Any,
    ) -> None:
        if channel is None:
            raise can.CanInitializationError("the zenoh interface needs a channel, e.g. vehicle")
        self.channel = channel  # as given: received messages carry it, as on python-can's buses
        self._receive_own = receive_own_messages
        self._epoch_unix_s = float(epoch_unix_s)
        self._can_protocol = can.CanProtocol.CAN_FD  # classic and FD frames alike
        try:
            settings = BusSettings(
                run_id=str(run_id),
                endpoints=[str(endpoint)],
                connect_timeout_s=connect_timeout_s,
                credentials_file=credentials_file,
            )
            credentials = settings.load_credentials()
            if credentials is not None and name not in (None, credentials.user):
                raise ValueError(f"name {name!r} is not the credentials' user {credentials.user!r}")
            default_name = f"can-{os.getpid()}-{next(_names)}"
            self.name = keys.check_name(credentials.user if credentials else name or default_name)
            self._writers = Writers(credentials.writers) if credentials is not None else None
            self._suffix = keys.can(str(channel))
            self._key = keys.full_key(settings.prefix, self._suffix)
            self._ready_key = keys.full_key(settings.prefix, keys.can_ready(str(channel)))
            self._session = open_session(settings, credentials)
        except (ValueError, ConnectionError) as err:
            raise can.CanInitializationError(f"zenoh CAN bus {channel!r}: {err}") from err
        self.channel_info = f"zenoh {self._key} via {endpoint}"
        self._rx: queue.Queue[can.Message] = queue.Queue()
        self._seq = itertools.count()
        self.malformed = 0
        self._rejects_log = LogLimiter(log)
        self.impostor = 0
        # Remote only: a bus never hears itself through Zenoh; send() queues its own echo.
        self._subscriber = self._session.declare_subscriber(
            self._key, self._on_sample, allowed_origin=zenoh.Locality.REMOTE
        )
        self._publisher = self._session.declare_publisher(
            self._key,
            congestion_control=zenoh.CongestionControl.BLOCK,
            express=True,
            allowed_destination=zenoh.Locality.REMOTE,
        )
        self._queryable = self._session.declare_queryable(
            self._ready_key, self._on_ready_query, allowed_origin=zenoh.Locality.REMOTE
        )
        try:
            self._handshake(settings.connect_timeout_s)
        except can.CanInitializationError:
            self._session.close()
            raise
        super().__init__(channel=channel, can_filters=can_filters, **kwargs)

    def _handshake(self, timeout_s: float) -> None:
        """Query every plugin bus open on the channel and wait for all their answers.

        Zenoh delivers a session's messages in order over each link, and the hub routes them in
        that order. So when a bus answers, it has already seen this bus's subscriber (declared
        before the query), and the answers come after the hub's reply to this publisher's
        interest, which lists the subscribers already there: past the handshake, frames flow
        both ways. Without it, the declarations would still be on their way when the
        constructor returns and the first frames would be dropped.
        """
        replies = self._session.get(
            self._ready_key,
            target=zenoh.QueryTarget.ALL,
            consolidation=zenoh.ConsolidationMode.NONE,
            timeout=timeout_s,
            allowed_destination=zenoh.Locality.REMOTE,
        )
        for reply in replies:
            if reply.err is not None:
                raise can.CanInitializationError(
                    f"{self.channel_info}: the buses open on the channel did not all answer the "
                    f"handshake within {timeout_s} s ({reply.err.payload.to_string()})"
                )

    def _on_ready_query(self, query: zenoh.Query) -> None:
        """Zenoh thread: answer a new bus's handshake (its subscriber is known here by now)."""
        query.reply(self._ready_key, self.name)

    def _on_sample(self, sample: zenoh.Sample) -> None:
        """Zenoh thread: decode and queue; count and drop what is malformed (a lockstep
        node's batch of frames whole: all its frames or none)."""
        try:
            attachment = sample.attachment.to_bytes() if sample.attachment is not None else None
            # no valid envelope: malformed
            frames = env_codec.decode_sample(attachment, sample.payload.to_bytes())
            envelope = frames[0][0]
            msgs = [decode_can_frame(payload) for _envelope, payload in frames]
        except (EnvelopeError, CanFrameError) as err:
            self.malformed += 1
            self._rejects_log.warning(
                "malformed", "%s: dropped malformed CAN sample: %s", self.channel_info, err
            )
            return
        if self._writers is not None and not self._writers.allows(self._suffix, envelope.publisher):
            self.impostor += 1
            self._rejects_log.warning(
                "impostor",
                "%s: dropped a frame claiming %r",
                self.channel_info,
                envelope.publisher,
            )
            return
        for msg in msgs:
            self._rx.put(self._received(msg, is_rx=True))

    def _received(self, msg: can.Message, is_rx: bool) -> can.Message:
        """A frame as this bus hands it out: stamped now (as hardware would), on its channel."""
        msg.timestamp = time.time()
        msg.is_rx = is_rx
        msg.channel = self.channel
        return msg

    def _recv_internal(self, timeout: float | None) -> tuple[can.Message | None, bool]:
        try:
            return self._rx.get(timeout=timeout), False
        except queue.Empty:
            return None, False

    def send(self, msg: can.Message, timeout: float | None = None) -> None:
        """Put one frame; created_s is now on this bus's clock (Unix time minus epoch).

        A frame that no receiver would accept (`can.Message`'s own checks: an FD remote frame,
        an id out of range, data not matching the dlc) raises `can.CanOperationError` here.
        """
        try:
            payload = encode_can_frame(msg)
            echo = decode_can_frame(payload)
        except (struct.error, CanFrameError) as err:
            raise can.CanOperationError(f"{self.channel_info}: invalid frame: {err}") from err
        now_s = time.time() - self._epoch_unix_s
        meta = Envelope(self.name, next(self._seq), now_s, now_s)
        try:
            self._publisher.put(payload, attachment=env_codec.encode(meta))
        except zenoh.ZError as err:
            raise can.CanOperationError(f"{self.channel_info}: send failed: {err}") from err
        if self._receive_own:
            self._rx.put(self._received(echo, is_rx=False))

    def shutdown(self) -> None:
        if self._is_shutdown:
            return
        super().shutdown()
        self._queryable.undeclare()
        self._subscriber.undeclare()
        self._publisher.undeclare()
        self._session.close()
