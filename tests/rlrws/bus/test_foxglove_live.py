"""The live view in Foxglove: what a Foxglove WebSocket client is advertised and sent is what
`decode_recording` writes of the same messages (topics, metadata, schemas, message data, log
times), every channel is advertised once, and the server binds a free loopback port only."""

from __future__ import annotations

import json
import socket
import time
from collections import Counter
from collections.abc import Iterator
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import pytest
from mcap.reader import make_reader
from pydantic import ValidationError
from support.foxglove_client import SUBPROTOCOLS, FoxgloveClient, Received
from support.foxglove_schemas import schema_value
from support.warning_messages import warning_message

from rlrws.bus import dbc, keys, mcap_format
from rlrws.bus.can_zenoh import encode_can_frame
from rlrws.bus.envelope import Envelope
from rlrws.bus.foxglove_live import LiveViews
from rlrws.bus.foxglove_settings import FoxgloveSettings, LiveViewError, check_free
from rlrws.bus.recorder import McapSink, RecorderSettings
from rlrws.bus.recording_views import decode_recording
from rlrws.j2735 import encode_frame
from rlrws.j2735.examples import rig_bsm, rig_spat
from rlrws.messages.can_frames import VehicleDynamics

UTC_EPOCH = datetime(2026, 6, 15, 14, 30, tzinfo=UTC)
EPOCH_NS = mcap_format.epoch_ns(UTC_EPOCH)
WARNING = f"/rlrws-warner/{keys.WARNER_WARNING}"
V2X = f"/obu-sim/{keys.OBU_V2X}"
READY = "/probe/ready"
PROBES = (READY, f"/raw{READY}")
"""The probe's channels: its decoded view and its raw channel, subscribed each in the server's
own time."""
WITHIN_S = 30.0  # a bound on waiting for the server's thread, never a measured time


def _warning(**fields: Any) -> bytes:
    return warning_message(
        **{"t_s": 0.3, "value": 3.5, "spat_stamp_s": 12.5, **fields}
    ).to_json_bytes()


def _payloads() -> list[tuple[str, str, bytes]]:
    """A run's kinds of messages: SPaT and BSMs (fixes), CAN, warnings whose fields an
    inferred schema would have declared three ways (an empty array, then numbers, then another
    field null), a BSM then a payload that does not decode on one J2735 key."""
    return [
        ("rsu-sim", keys.V2X_AIR, encode_frame(rig_spat(UTC_EPOCH))),
        ("obu-sim", keys.OBU_GNSS, encode_frame(rig_bsm())),
        ("obu-sim", keys.OBU_V2X, encode_frame(rig_bsm(dsecond_ms=500))),
        ("obu-sim", keys.OBU_V2X, b"\xff\x00junk"),
        (
            "obu-sim",
            "can/vehicle",
            encode_can_frame(dbc.encode(VehicleDynamics(12.5, -0.5, False))),
        ),
        ("rlrws-warner", keys.WARNER_WARNING, _warning()),
        ("rlrws-warner", keys.WARNER_WARNING, _warning(plan_u=(1.5,))),
        ("rlrws-warner", keys.WARNER_WARNING, _warning(spat_stamp_s=None)),
    ]


class Recording:
    """A recording made as the recorder makes it, each message also shown live."""

    def __init__(self, path: Path, live: LiveViews) -> None:
        self.sink = McapSink(path, {"utc_epoch_ns": str(EPOCH_NS)}, EPOCH_NS)
        self.live = live
        self.seq = 0
        self.t_s = 0.0

    def put(self, publisher: str, key: str, payload: bytes) -> None:
        self.t_s += 0.05
        meta = Envelope(publisher, self.seq, self.t_s, self.t_s + 0.01, key)
        self.live.log(publisher, key, self.sink.write(meta, self.t_s + 0.01, payload))
        self.seq += 1


def _until(done: Any, then: Any = None, what: Any = None) -> None:
    """Wait for the client's thread to have heard something (`then()` at every try;
    `what()` says what is missing when it never comes)."""
    deadline = time.monotonic() + WITHIN_S
    while not done():
        assert time.monotonic() < deadline, f"the client never heard it: {what() if what else ''}"
        if then is not None:
            then()
        time.sleep(0.01)


@pytest.fixture(scope="module")
def live_run(tmp_path_factory: pytest.TempPathFactory) -> Iterator[tuple[Received, Path]]:
    """Every payload recorded and shown live once; then, once the client has subscribed to
    everything advertised, all of them again (what a subscribed client is sent); the client's
    record and the decoded recording."""
    folder = tmp_path_factory.mktemp("live")
    live = LiveViews(FoxgloveSettings(port=0), EPOCH_NS, "run-1")
    client = FoxgloveClient(live.url).connected()
    recording = Recording(folder / "raw.mcap", live)
    try:
        for payload in _payloads():
            recording.put(*payload)
        # every channel heard once (the server takes a client's subscriptions in its own
        # time), then the probe, advertised last: its first message comes after every other
        # subscription is in
        _until(
            lambda: _heard_all(client),
            lambda: [client.subscribe_unheard(), *(recording.put(*p) for p in _payloads())],
            lambda: _unheard(client),
        )
        # subscribing again here too: the client answers a refused subscription at most every
        # RETRY_S, so a refusal that comes sooner after its last try is left to this loop
        _until(
            lambda: set(PROBES) <= set(client.received.messages),
            lambda: [
                client.subscribe_unheard(),
                recording.put("probe", "ready", b'{"ready": true}'),
            ],
        )
        for payload in _payloads():
            recording.put(*payload)
        last = recording.seq
        recording.put("probe", "ready", b'{"ready": true}')  # sent after all of the round
        _until(lambda: client.received.messages[READY][-1][1]["seq"] == last)
    finally:
        recording.sink.finish()
        live.close()
    received = client.wait_closed(WITHIN_S)
    decode_recording(folder / "raw.mcap", folder / "decoded.mcap")
    yield received, folder / "decoded.mcap"


def _unheard(client: FoxgloveClient) -> set[str]:
    """The channels advertised to the client that it has had no message on."""
    received = client.received
    return {c["topic"] for c in received.channels.values()} - set(received.messages)


def _heard_all(client: FoxgloveClient) -> bool:
    """Whether the client has had a message on every channel it was advertised."""
    return not _unheard(client)


def _file_channels(path: Path) -> dict[str, dict[str, Any]]:
    with path.open("rb") as stream:
        summary = make_reader(stream).get_summary()
    assert summary is not None
    out = {}
    for channel in summary.channels.values():
        schema = summary.schemas[channel.schema_id]
        out[channel.topic] = {
            "encoding": channel.message_encoding,
            "metadata": dict(channel.metadata),
            "schemaName": schema.name,
            "schemaEncoding": schema.encoding,
            "schema": schema_value(schema.encoding, schema.data),
        }
    return out


def _file_messages(path: Path) -> dict[tuple[str, int], dict[str, Any]]:
    with path.open("rb") as stream:
        return {
            (channel.topic, msg.log_time): (
                json.loads(msg.data) if channel.message_encoding == "json" else msg.data
            )
            for _schema, channel, msg in make_reader(stream).iter_messages()
        }


def test_a_client_is_advertised_the_recordings_channels_with_their_schemas(
    live_run: tuple[Received, Path],
) -> None:
    received, decoded = live_run
    assert received.subprotocol in SUBPROTOCOLS
    live = {
        topic: {
            "encoding": channel["encoding"],
            "metadata": channel["metadata"],
            "schemaName": channel["schemaName"],
            "schemaEncoding": channel["schemaEncoding"],
            "schema": schema_value(channel["schemaEncoding"], channel["schema"]),
        }
        for topic, channel in received.latest.items()
    }
    recorded = _file_channels(decoded)
    assert live == recorded
    assert {WARNING, "/fix/ego", "/rsu-sim/v2x/air", "/raw/rsu-sim/v2x/air"} <= set(live)
    assert live["/fix/ego"]["schemaName"] == "foxglove.LocationFix"
    assert sum(1 for t in received.latest.values() if t["topic"].startswith("/fix/")) == 2


def test_every_channel_is_advertised_once_with_the_schema_of_its_recording(
    live_run: tuple[Received, Path],
) -> None:
    """A schema is the key's from the first message on: the warnings' (whose fields an
    inferred schema would have declared three ways) and a J2735 channel's, whose BSM and
    undecodable payload are both valid against it."""
    received, _ = live_run
    advertised = Counter(c["topic"] for c in received.channels.values())
    assert set(advertised.values()) == {1}
    assert {WARNING, f"/raw{WARNING}", "/fix/ego", "/obu-sim/can/vehicle", V2X} <= set(advertised)
    names = {c["topic"]: c["schemaName"] for c in received.channels.values()}
    assert (names[WARNING], names[V2X]) == ("rlrws.WarningMessage", "j2735.MessageFrame")


def test_a_subscribed_client_is_sent_every_message_as_the_recording_holds_it(
    live_run: tuple[Received, Path],
) -> None:
    received, decoded = live_run
    recorded = _file_messages(decoded)
    sent = {(t, ns): msg for t, msgs in received.messages.items() for ns, msg in msgs}
    assert sent.items() <= recorded.items()
    # what was recorded once the client had heard a probe on both its channels reached it
    # whole, on every channel
    subscribed_ns = max(received.messages[probe][0][0] for probe in PROBES)
    after = {(t, ns) for t, ns in recorded if ns > subscribed_ns}
    assert after <= set(sent)
    topics = {t for t, _ns in after}
    assert {WARNING, "/fix/ego", "/rsu-sim/v2x/air", "/obu-sim/can/vehicle"} <= topics
    spats = [m for (t, _), m in sent.items() if t == "/rsu-sim/v2x/air"]
    assert spats and all(m["message"]["value"]["SPAT"]["intersections"] for m in spats)


def test_the_server_binds_loopback_only() -> None:
    for host in ("0.0.0.0", "192.168.1.10", "localhost", "::"):
        with pytest.raises(ValidationError, match="not a loopback address"):
            FoxgloveSettings(host=host)
    with pytest.raises(ValidationError, match="not a loopback address"):
        RecorderSettings.model_validate(
            {
                "node": {"name": "r", "bus": {"run_id": "r"}},
                "out": "x.mcap",
                "foxglove": {"host": ""},
            }
        )
    assert FoxgloveSettings().host == "127.0.0.1"


def test_a_port_in_use_is_one_line_saying_where() -> None:
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        settings = FoxgloveSettings(port=port)
        with pytest.raises(LiveViewError) as err:
            check_free(settings)
        assert (
            str(err.value) == f"cannot serve Foxglove on 127.0.0.1:{port}: Address already in use"
        )
        with pytest.raises(
            LiveViewError, match=f"^cannot serve Foxglove on 127.0.0.1:{port}: "
        ) as err:
            LiveViews(settings, EPOCH_NS, "run-1")
        assert "\n" not in str(err.value)
