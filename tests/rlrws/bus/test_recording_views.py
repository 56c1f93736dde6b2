"""The decoded views of a recording, as Foxglove and Lichtblick read them: registered
encodings, a schema per channel from its key's model that every message is valid against (a
payload the model refuses kept as hex with the model's error), the Foxglove SDK's LocationFix
of the BSMs, UTC times, and a torn recording decoded as far as it goes."""

from __future__ import annotations

import json
from concurrent.futures import ThreadPoolExecutor
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import can
import foxglove.messages
import jsonschema
import pytest
from mcap.reader import make_reader
from mcap.well_known import MessageEncoding, SchemaEncoding
from support.foxglove_schemas import channel_message, foxglove_problems, protobuf_message
from support.warning_messages import warning_message

from rlrws.bus import dbc, keys, mcap_format, recording_views
from rlrws.bus.can_zenoh import encode_can_frame
from rlrws.bus.envelope import Envelope
from rlrws.bus.recorder import McapSink, RecorderSettings
from rlrws.bus.recording_views import (
    add_decoded_channels,
    decode_recording,
    ensure_decoded,
    is_decoded,
    is_whole,
)
from rlrws.j2735 import encode_frame
from rlrws.j2735.examples import rig_bsm, rig_spat
from rlrws.messages.can_frames import VehicleDynamics
from rlrws.messages.heartbeat import Heartbeat
from rlrws.messages.warning import WarningMessage

UTC_EPOCH = datetime(2026, 6, 15, 14, 30, tzinfo=UTC)
EPOCH_NS = mcap_format.epoch_ns(UTC_EPOCH)
Payload = tuple[str, str, float, bytes]  # publisher, key, t_s, payload


def _record(path: Path, payloads: list[Payload], finish: bool = True) -> None:
    """A raw recording as the recorder writes it, each message delivered 0.1 s after it was
    created."""
    sink = McapSink(path, {"utc_epoch_ns": str(EPOCH_NS)}, EPOCH_NS)
    for seq, (publisher, key, t_s, payload) in enumerate(payloads):
        sink.write(Envelope(publisher, seq, t_s, t_s + 0.1, key), t_s + 0.1, payload)
    if finish:
        sink.finish()


def _can(value: VehicleDynamics) -> bytes:
    return encode_can_frame(dbc.encode(value))


def _warning(**fields: Any) -> WarningMessage:
    return warning_message(**{"t_s": 0.3, **fields})


def _heartbeat() -> bytes:
    """A heartbeat as a node sends it: `reason` null, no `t_s`."""
    return Heartbeat(name="rlrws-warner", state="ok", counters={"sent": 3}).to_json_bytes()


def _run_payloads() -> list[Payload]:
    spat = encode_frame(rig_spat(UTC_EPOCH))
    ego, other = rig_bsm(), rig_bsm(dsecond_ms=500)
    warning = _warning(value=3.5, spat_stamp_s=None, plan_u=(None, 1.0))
    frame = can.Message(arbitration_id=0x7FF, data=[1], is_extended_id=False)
    return [
        ("rsu-sim", keys.V2X_AIR, 0.0, spat),
        ("rsu-sim", keys.V2X_AIR, 0.05, encode_frame(other)),  # on the air: not a fix
        ("obu-sim", keys.OBU_GNSS, 0.1, encode_frame(ego)),
        ("obu-sim", keys.OBU_V2X, 0.1, encode_frame(other)),
        ("obu-sim", keys.OBU_V2X, 0.2, b"\xff\x00junk"),
        ("obu-sim", "can/vehicle", 0.2, _can(VehicleDynamics(12.5, -0.5, False))),
        ("obu-sim", "can/vehicle", 0.3, encode_can_frame(frame)),  # not in the DBC
        ("rlrws-warner", "can/vehicle", 0.3, b"\x00short"),
        ("rlrws-warner", keys.WARNER_WARNING, 0.3, warning.to_json_bytes()),
        ("rlrws-warner", keys.WARNER_WARNING, 0.4, _warning(value=4.0).to_json_bytes()),
        ("rlrws-warner", keys.node_status("rlrws-warner"), 0.4, _heartbeat()),
        ("rig", keys.TRUTH_SIGNAL, 0.4, b'{"t_s": NaN, "state": "R"}'),  # not SignalTruth
        ("rig", "probe", 0.5, b"[1, 2]"),  # JSON, but not an object
    ]


def _messages(path: Path) -> list[tuple[Any, Any, Any]]:
    with path.open("rb") as stream:
        return list(make_reader(stream).iter_messages(log_time_order=False))


@pytest.fixture(scope="module")
def decoded(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("views") / "run.mcap"
    _record(path, _run_payloads())
    assert decode_recording(path, path) == len(_run_payloads())
    return path


def test_every_channel_has_registered_encodings_and_a_foxglove_schema(decoded: Path) -> None:
    with decoded.open("rb") as stream:
        summary = make_reader(stream).get_summary()
    assert summary is not None
    for channel in summary.channels.values():
        schema = summary.schemas[channel.schema_id]
        if channel.topic.startswith("/fix/"):  # Foxglove's own type, as the SDK defines it
            assert (channel.message_encoding, schema.encoding) == ("protobuf", "protobuf")
            assert schema.name == "foxglove.LocationFix"
            assert schema.data == foxglove.messages.LocationFix.get_schema().data
            continue
        assert channel.message_encoding == MessageEncoding.JSON, channel.topic
        assert schema.encoding == SchemaEncoding.JSONSchema, channel.topic
        jsonschema.Draft202012Validator.check_schema(json.loads(schema.data))
        assert foxglove_problems(json.loads(schema.data)) == [], channel.topic
    names = [s.name for s in summary.schemas.values()]
    assert len(names) == len(set(names))  # Foxglove keys its datatypes by schema name


def test_a_key_with_a_model_has_the_model_s_schema_before_any_message(decoded: Path) -> None:
    """Two warners' warnings and every heartbeat: one schema record per model, with its
    required fields, whoever published."""
    with decoded.open("rb") as stream:
        summary = make_reader(stream).get_summary()
    assert summary is not None
    by_topic = {c.topic: summary.schemas[c.schema_id] for c in summary.channels.values()}
    warning = by_topic["/rlrws-warner/warner/warning"]
    assert warning.name == "rlrws.WarningMessage"
    message = json.loads(warning.data)["properties"]["message"]
    assert {"t_s", "value", "color", "status"} <= set(message["required"])
    assert by_topic["/rlrws-warner/node/rlrws-warner/status"].name == "rlrws.Heartbeat"
    assert by_topic["/obu-sim/can/vehicle"].name == "rlrws.CanFrame"
    assert by_topic["/rig/probe"].name == "rlrws.JsonObject"


def test_every_message_is_valid_against_its_channel_s_schema(decoded: Path) -> None:
    messages = _messages(decoded)
    assert len(messages) > 2 * len(_run_payloads())  # raw, decoded and the fixes
    for schema, channel, msg in messages:
        body = channel_message(channel.message_encoding, schema.name, schema.data, msg.data)
        if channel.message_encoding == "protobuf":
            continue  # it decodes with its schema: that is what protobuf checks
        validator = jsonschema.Draft202012Validator(json.loads(schema.data))
        assert [e.message for e in validator.iter_errors(body)] == [], channel.topic


def test_topics_are_one_per_publisher_and_key_and_hold_no_run_id(decoded: Path) -> None:
    topics = {c.topic for _s, c, _m in _messages(decoded)}
    assert {"/obu-sim/can/vehicle", "/rlrws-warner/can/vehicle"} <= topics
    assert {"/raw/obu-sim/can/vehicle", "/raw/rlrws-warner/can/vehicle"} <= topics
    assert {"/fix/ego", "/fix/12345678"} == {t for t in topics if t.startswith("/fix/")}


def test_bsms_become_location_fixes_of_the_ego_and_the_connected_vehicles(
    decoded: Path,
) -> None:
    fixes = {
        c.topic: (protobuf_message(s.name, s.data, m.data), m.log_time)
        for s, c, m in _messages(decoded)
        if c.topic.startswith("/fix/")
    }
    ego, log_ns = fixes["/fix/ego"]
    core = rig_bsm().core
    assert ego.latitude == pytest.approx(core.lat_deg, abs=1e-7)
    assert ego.longitude == pytest.approx(core.lon_deg, abs=1e-7)
    assert ego.altitude == pytest.approx(270.3)
    assert ego.frame_id == "ego"
    assert list(ego.position_covariance) == pytest.approx([2.25, 0, 0, 0, 2.25, 0, 0, 0, 0])
    assert ego.position_covariance_type == 1  # APPROXIMATED
    assert (ego.timestamp.seconds, ego.timestamp.nanos) == (EPOCH_NS // 10**9, 100_000_000)
    assert log_ns == EPOCH_NS + 200_000_000  # delivered
    assert fixes["/fix/12345678"][0].frame_id == "12345678"


def test_times_are_utc_nanoseconds_of_the_run_clock(decoded: Path) -> None:
    for _schema, channel, msg in _messages(decoded):
        assert msg.log_time >= EPOCH_NS, channel.topic
        if channel.topic == "/rlrws-warner/warner/warning":
            body = json.loads(msg.data)
            assert msg.log_time == EPOCH_NS + round(body["deliver_at_s"] * 1e9)
            assert msg.publish_time == EPOCH_NS + round(body["created_s"] * 1e9)


def test_payloads_are_decoded_or_kept_as_hex_with_the_reason(decoded: Path) -> None:
    bodies = {}
    for _s, channel, msg in _messages(decoded):
        if not channel.topic.startswith(("/raw/", "/fix/")):
            bodies.setdefault(channel.topic, []).append(json.loads(msg.data))
    dynamics, foreign = bodies["/obu-sim/can/vehicle"]
    assert dynamics["message"]["name"] == "VEHICLE_DYNAMICS"
    assert dynamics["message"]["signals"]["WheelSpeed"] == pytest.approx(12.5, abs=0.01)
    assert "signals" not in foreign["message"] and foreign["message"]["arbitration_id"] == 0x7FF
    (short,) = bodies["/rlrws-warner/can/vehicle"]
    assert short["decoder"] == "hex" and short["hex"] == b"\x00short".hex() and short["error"]
    assert [w["message"]["value"] for w in bodies["/rlrws-warner/warner/warning"]] == [3.5, 4]
    (heartbeat,) = bodies["/rlrws-warner/node/rlrws-warner/status"]
    assert heartbeat["message"]["reason"] is None and heartbeat["message"]["counters"]
    (signal,) = bodies["/rig/truth/signal"]  # JSON, but not what SignalTruth accepts
    assert signal["decoder"] == "hex" and "SignalTruth" in signal["error"]
    assert bodies["/rig/probe"][0]["decoder"] == "hex"
    assert "not an object" in bodies["/rig/probe"][0]["error"]


def test_a_torn_recording_is_decoded_as_far_as_it_goes(tmp_path: Path) -> None:
    """A killed recorder leaves no summary and maybe half a chunk: the rewritten file is
    complete, with every message before the tear."""
    path = tmp_path / "torn.mcap"
    payloads = [("rig", keys.TRUTH_SIGNAL, k * 0.1, b'{"k": %d}' % k) for k in range(3000)]
    _record(path, payloads, finish=False)
    data = path.read_bytes()
    path.write_bytes(data[: len(data) - 100])
    assert add_decoded_channels(path)
    with path.open("rb") as stream:
        assert make_reader(stream).get_summary() is not None
    kept = [m for _s, c, m in _messages(path) if c.topic == "/rig/truth/signal"]
    assert 0 < len(kept) < len(payloads)


def test_a_recording_that_does_not_decode_is_left_as_it_was(tmp_path: Path) -> None:
    path = tmp_path / "recording.mcap"
    path.write_bytes(b"not an mcap file")
    assert not add_decoded_channels(path)
    assert path.read_bytes() == b"not an mcap file"
    assert [p.name for p in tmp_path.iterdir()] == ["recording.mcap"]
    assert not add_decoded_channels(tmp_path / "missing.mcap")


@pytest.mark.parametrize(
    ("time_mode", "log_time", "run_mode"),
    [
        ("realtime", "delivery", "lockstep"),  # the rig's observer of a lockstep run
        ("lockstep", "clock", "lockstep"),
        ("realtime", "clock", "realtime"),
    ],
)
def test_the_metadata_names_the_run_s_time_mode(
    time_mode: str, log_time: str, run_mode: str
) -> None:
    """An observer of a lockstep run runs its own node on the wall clock."""
    settings = RecorderSettings.model_validate(
        {
            "node": {"name": "recorder", "bus": {"run_id": "r"}, "time_mode": time_mode},
            "out": "x.mcap",
            "log_time": log_time,
        }
    )
    assert settings.run_time_mode == run_mode


def test_a_raw_recording_gets_its_views_on_first_use_and_only_then(tmp_path: Path) -> None:
    """A run's recording as the recorder leaves it (raw frames only) is not decoded;
    `ensure_decoded` adds the same views `decode_recording` makes, once: a second use finds
    them and leaves the file as it is."""
    path, reference = tmp_path / "recording.mcap", tmp_path / "reference.mcap"
    _record(path, _run_payloads())
    assert is_whole(path) and not is_decoded(path)
    assert {c.topic for _s, c, _m in _messages(path)} == {
        mcap_format.raw_topic(p, k) for p, k, _t, _b in _run_payloads()
    }
    decode_recording(path, reference)
    assert ensure_decoded(path) and is_decoded(path)
    assert path.read_bytes() == reference.read_bytes()
    stat = path.stat()
    assert ensure_decoded(path)
    assert (path.stat().st_mtime_ns, path.stat().st_ino) == (stat.st_mtime_ns, stat.st_ino)


def test_a_torn_recording_is_neither_whole_nor_decoded(tmp_path: Path) -> None:
    path = tmp_path / "torn.mcap"
    _record(path, _run_payloads(), finish=False)
    assert not is_whole(path) and not is_decoded(path)
    assert ensure_decoded(path) and is_whole(path) and is_decoded(path)
    assert not is_whole(tmp_path / "missing.mcap") and not is_decoded(tmp_path / "missing.mcap")


def test_two_first_uses_at_once_decode_once(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    path = tmp_path / "recording.mcap"
    _record(path, _run_payloads())
    calls: list[Path] = []
    real = recording_views.add_decoded_channels

    def counted(recording: Path) -> bool:
        calls.append(recording)
        return real(recording)

    monkeypatch.setattr(recording_views, "add_decoded_channels", counted)
    with ThreadPoolExecutor(2) as pool:
        results = list(pool.map(ensure_decoded, [path, path]))
    assert results == [True, True] and calls == [path]
    assert is_decoded(path)
