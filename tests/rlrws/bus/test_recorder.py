"""The recorder: a lockstep participant in-process, the rlrws-record command, and the
recording's layout for Foxglove (encodings, schemas, LocationFix, UTC times)."""

from __future__ import annotations

import json
import signal
import socket
import subprocess
import sys
import threading
import time
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import can
import pytest
from mcap.reader import make_reader
from support.warning_messages import warning_message

from rlrws.bus import keys, mcap_format
from rlrws.bus.can_zenoh import encode_can_frame
from rlrws.bus.config import BusSettings
from rlrws.bus.coordinator import LockstepCoordinator
from rlrws.bus.link import LinkSettings
from rlrws.bus.node import Node, NodeSettings
from rlrws.bus.recorder import Recorder, RecorderSettings
from rlrws.common.types import Phase
from rlrws.messages.truth import SignalGroupTruth, SignalTruth

pytestmark = [pytest.mark.timeout(60), pytest.mark.processes]
UTC_EPOCH = datetime(2026, 6, 15, 14, 30, tzinfo=UTC)


def _spat_frame() -> bytes:
    from rlrws.j2735 import encode_frame
    from rlrws.j2735.examples import rig_spat

    return encode_frame(rig_spat(datetime(2026, 6, 1, 12, tzinfo=UTC)))


def _truth(k: int) -> bytes:
    """A signal truth sample, told apart by its phase index."""
    red = SignalGroupTruth(state=Phase.RED, min_end_s=30.0, max_end_s=30.0, likely_end_s=30.0)
    return SignalTruth(
        t_s=k * 0.1,
        utc="2026-06-15T14:30:00+00:00",
        tls_id="C",
        phase_index=k,
        ego_signal_group=2,
        signal_groups={2: red},
    ).to_json_bytes()


def _warning(value: float) -> bytes:
    return warning_message(value=value).to_json_bytes()


def _read(path: Path) -> list[tuple[str, dict[str, str], int, int, bytes]]:
    """(topic, channel metadata, publish_time, log_time, data) of every message; data is the
    payload as sent for raw channels, the JSON message otherwise."""
    with path.open("rb") as stream:
        reader = make_reader(stream)
        return [
            (
                channel.topic,
                dict(channel.metadata),
                msg.publish_time,
                msg.log_time,
                mcap_format.raw_payload(msg.data)
                if schema.name == mcap_format.RAW_SCHEMA_NAME
                else msg.data,
            )
            for schema, channel, msg in reader.iter_messages(log_time_order=False)
        ]


def _decoded(records: list[tuple[str, dict[str, str], int, int, bytes]], topic: str) -> list[Any]:
    return [json.loads(r[4]) for r in records if r[0] == topic]


def test_lockstep_recording_has_exact_times_and_decoded_channels(
    tmp_path: Path, hub: BusSettings
) -> None:
    rig = Node(NodeSettings(name="rig", bus=hub, time_mode="lockstep"))
    rsu = Node(NodeSettings(name="rsu", bus=hub.connecting(), time_mode="lockstep"))
    spat = _spat_frame()
    air = rsu.publisher(keys.V2X_AIR, LinkSettings(latency_s=0.150))
    can_pub = rsu.publisher(keys.can("vehicle"))
    rsu.subscribe(keys.TRUTH_SIGNAL, lambda _p, _m: (air.put(spat), air.put(b"\xff\x00junk")))
    frame = can.Message(arbitration_id=0x123, data=[1, 2], is_extended_id=False)
    rsu.timer(0.5, lambda now_s: can_pub.put(encode_can_frame(frame)))
    out = tmp_path / "run.mcap"
    node = NodeSettings(
        name="recorder", bus=hub.connecting(), time_mode="lockstep", utc_epoch=UTC_EPOCH
    )
    recorder = Recorder(RecorderSettings(node=node, out=out))
    threads = [threading.Thread(target=n, daemon=True) for n in (rsu.run, recorder.run)]
    for thread in threads:
        thread.start()
    truth = rig.publisher(keys.TRUTH_SIGNAL)
    coordinator = LockstepCoordinator(rig, ["rsu", "recorder"])
    try:
        coordinator.wait_ready(10)
        for k in range(1, 11):
            truth.put(_truth(k), created_s=k * 0.1)
            coordinator.advance_to(k * 0.1)
    finally:
        coordinator.close()
        rsu.stop()
        recorder.stop()
        for thread in threads:
            thread.join(5)
        rig.close()
    records = _read(out)
    air_raw = [r for r in records if r[0] == "/raw/rsu/v2x/air"]
    assert len(air_raw) == 2 * 8  # truth after t=0.85 is still in the air at t=1.0
    for _topic, meta, publish_ns, log_ns, _data in air_raw:
        assert meta == {"publisher": "rsu", "key": keys.V2X_AIR}
        assert log_ns - publish_ns in (150_000_000, 150_000_001, 149_999_999)
    assert {r[4] for r in air_raw} == {spat, b"\xff\x00junk"}
    decoded = _decoded(records, "/rsu/v2x/air")
    good = [d for d in decoded if d["decoder"] == "j2735"]
    bad = [d for d in decoded if d["decoder"] == "hex"]
    assert len(good) == len(bad) == 8
    assert "SPAT" in good[0]["message"]["value"]
    assert bad[0]["hex"] == "ff006a756e6b" and bad[0]["error"] and "message" not in bad[0]
    truths = _decoded(records, "/rig/truth/signal")
    assert [t["message"]["phase_index"] for t in truths] == list(range(1, 11))
    assert all(t["created_s"] == t["deliver_at_s"] for t in truths)
    cans = _decoded(records, "/rsu/can/vehicle")
    assert [c["message"]["arbitration_id"] for c in cans] == [0x123, 0x123, 0x123]  # 0, .5, 1
    truth_logs = [r[3] for r in records if r[0] == "/raw/rig/truth/signal"]
    epoch_ns = 1_781_533_800_000_000_000  # the run's utc_epoch: 2026-06-15T14:30:00Z
    assert truth_logs == [epoch_ns + round(k * 0.1 * 1e9) for k in range(1, 11)]
    assert records and not any("@clock" in r[0] for r in records)  # grants, acks: not asked
    with out.open("rb") as stream:  # the raw messages keep the envelopes' times exactly
        exact = [
            mcap_format.raw_times(msg.data)
            for _s, channel, msg in make_reader(stream).iter_messages(
                topics=["/raw/rig/truth/signal"]
            )
        ]
    assert exact == [(k * 0.1, k * 0.1) for k in range(1, 11)]


@pytest.mark.parametrize("record_clock", [False, True])
def test_the_lockstep_protocol_is_recorded_when_asked(
    tmp_path: Path, hub: BusSettings, record_clock: bool
) -> None:
    rig = Node(NodeSettings(name="rig", bus=hub, time_mode="lockstep"))
    rsu = Node(NodeSettings(name="rsu", bus=hub.connecting(), time_mode="lockstep"))
    rsu.subscribe(keys.TRUTH_SIGNAL, lambda _p, _m: None)
    out = tmp_path / "run.mcap"
    node = NodeSettings(name="recorder", bus=hub.connecting(), time_mode="realtime")
    recorder = Recorder(
        RecorderSettings(node=node, out=out, log_time="delivery", record_clock=record_clock)
    )
    threads = [threading.Thread(target=n, daemon=True) for n in (rsu.run, recorder.run)]
    for thread in threads:
        thread.start()
    truth = rig.publisher(keys.TRUTH_SIGNAL)
    coordinator = LockstepCoordinator(rig, ["rsu"])
    try:
        coordinator.wait_ready(10, observers=("recorder",))
        for k in range(1, 4):
            truth.put(b"{}", created_s=k * 0.1)
            coordinator.advance_to(k * 0.1)
    finally:
        coordinator.close()
        rsu.stop()
        time.sleep(0.2)  # what is in flight to the recorder
        recorder.stop()
        for thread in threads:
            thread.join(5)
        rig.close()
    records = _read(out)
    recorded = {r[1]["key"] for r in records}
    assert keys.TRUTH_SIGNAL in recorded
    clock = {k for k in recorded if k.startswith("@clock/")}
    assert bool(clock) is record_clock
    if record_clock:
        assert {"/raw/rsu/@clock/ack/rsu", "/rsu/@clock/ack/rsu"} <= {r[0] for r in records}
        assert {"@clock/grant", "@clock/grant/rsu"} & clock


def test_record_command_runs_alone_and_stops_on_sigterm(tmp_path: Path, hub: BusSettings) -> None:
    rig = Node(NodeSettings(name="rig", bus=hub))
    recorder_up = threading.Event()
    rig.subscribe(keys.node_status("recorder"), lambda _p, _m: recorder_up.set())
    warning = rig.publisher(keys.WARNER_WARNING)
    probe = rig.publisher("probe")
    thread = threading.Thread(target=rig.run, daemon=True)
    thread.start()
    try:
        out = tmp_path / "alone.mcap"
        cmd = [
            sys.executable,
            "-m",
            "rlrws.bus.recorder",
            "--run-id",
            hub.run_id,
            "--endpoint",
            hub.endpoints[0],
            "--out",
            str(out),
        ]
        proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
        assert recorder_up.wait(20)
        for _ in range(3):
            warning.put(_warning(12.5))
            probe.put(b"not json")
        time.sleep(0.5)
        proc.send_signal(signal.SIGTERM)
        assert proc.wait(timeout=10) == 0, proc.stdout.read() if proc.stdout else ""
        records = _read(out)
        warnings = _decoded(records, "/rig/warner/warning")
        assert [w["message"]["value"] for w in warnings] == [12.5] * 3
        probes = _decoded(records, "/rig/probe")
        assert [p["decoder"] for p in probes] == ["hex"] * 3
        assert all(r[3] >= r[2] for r in records)
    finally:
        rig.stop()
        thread.join(5)


def test_record_command_rejects_bad_arguments(tmp_path: Path) -> None:
    cmd = [
        sys.executable,
        "-m",
        "rlrws.bus.recorder",
        "--run-id",
        "x",
        "--endpoint",
        "tcp/0.0.0.0:1",
        "--out",
        str(tmp_path / "x.mcap"),
    ]
    proc = subprocess.run(cmd, capture_output=True, timeout=30)
    assert proc.returncode == 2 and b"not allowed" in proc.stderr


def test_raw_only_recording_decodes_afterwards_as_at_its_end(
    tmp_path: Path, hub: BusSettings
) -> None:
    """`decode` off writes raw channels only; `decode_recording` adds the same decoded view a
    recorder adds when it stops (times to the nanosecond), in place too, and leaves nothing
    behind on bad input."""
    from rlrws.bus.recording_views import decode_recording

    rig = Node(NodeSettings(name="rig", bus=hub, time_mode="lockstep"))
    air = rig.publisher(keys.V2X_AIR, LinkSettings(latency_s=0.150))
    truth = rig.publisher(keys.TRUTH_SIGNAL)
    spat = _spat_frame()
    outs = {True: tmp_path / "live.mcap", False: tmp_path / "raw.mcap"}
    recorders = [
        Recorder(
            RecorderSettings(
                node=NodeSettings(name=f"rec-{live}", bus=hub.connecting()),
                out=out,
                log_time="delivery",
                decode=live,
            )
        )
        for live, out in outs.items()
    ]
    threads = [threading.Thread(target=r.run, daemon=True) for r in recorders]
    for thread in threads:
        thread.start()
    coordinator = LockstepCoordinator(rig, [])
    try:
        coordinator.wait_ready(10, observers=[r.node.name for r in recorders])
        for k in range(1, 6):
            air.put(spat, created_s=k * 0.1)
            air.put(b"\xff\x00junk", created_s=k * 0.1)
            truth.put(_truth(k), created_s=k * 0.1)
            coordinator.advance_to(k * 0.1)
    finally:
        for recorder in recorders:
            recorder.stop()
        for thread in threads:
            thread.join(5)
        coordinator.close()
        rig.close()
    raw = _read(outs[False])
    assert raw and all(r[0].startswith("/raw/") for r in raw)
    decoded_path = tmp_path / "decoded.mcap"
    assert decode_recording(outs[False], decoded_path) == len(raw)
    assert _read(outs[False]) == raw  # the input is left as it was

    def view(path: Path) -> list[tuple[str, int, int, dict[str, object]]]:
        rows = []
        for topic, _meta, pub, log_ns, data in _read(path):
            if not topic.startswith("/raw/") and "/node/" not in topic:  # data, not heartbeats
                body = json.loads(data)
                body.pop("created_s")
                body.pop("deliver_at_s")
                rows.append((topic, pub, log_ns, body))
        return sorted(rows, key=repr)

    live_view = view(outs[True])
    assert len(live_view) == 15
    assert {row[3]["decoder"] for row in live_view} == {"j2735", "hex", "json"}
    assert view(decoded_path) == live_view
    assert decode_recording(outs[False], outs[False]) == len(raw)  # in place
    assert view(outs[False]) == live_view
    assert decode_recording(outs[False], outs[False]) == len(raw)  # again: made anew
    assert view(outs[False]) == live_view
    (tmp_path / "bad.mcap").write_bytes(b"not an mcap file")
    with pytest.raises(Exception, match="[Mm]agic|mcap|MCAP"):
        decode_recording(tmp_path / "bad.mcap", tmp_path / "never.mcap")
    assert not list(tmp_path.glob("never.mcap*"))


def test_record_command_decode_from_reports_bad_input(tmp_path: Path) -> None:
    cmd = [sys.executable, "-m", "rlrws.bus.recorder", "--decode-from"]
    missing = subprocess.run(
        [*cmd, str(tmp_path / "none.mcap"), "--out", str(tmp_path / "o.mcap")],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert missing.returncode == 2
    assert "none.mcap" in missing.stderr
    no_out = subprocess.run(
        [*cmd, str(tmp_path / "none.mcap")], capture_output=True, text=True, timeout=60
    )
    assert no_out.returncode == 2 and "--out" in no_out.stderr
    assert not (tmp_path / "o.mcap").exists()


@pytest.mark.parametrize(("flags", "expected"), [([], False), (["--with-clock"], True)])
def test_record_command_records_the_clock_only_when_asked(flags: list[str], expected: bool) -> None:
    from rlrws.bus.recorder import _parser, _settings

    parser = _parser()
    args = parser.parse_args(["--run-id", "r1", "--out", "x.mcap", "--observe", *flags])
    assert _settings(args, parser).record_clock is expected


@pytest.mark.parametrize(
    ("flags", "port"), [([], None), (["--foxglove"], 8765), (["--foxglove", "9000"], 9000)]
)
def test_record_command_serves_foxglove_only_when_asked(flags: list[str], port: int | None) -> None:
    from rlrws.bus.recorder import _parser, _settings

    parser = _parser()
    args = parser.parse_args(["--run-id", "r1", "--out", "x.mcap", *flags])
    live = _settings(args, parser).foxglove
    assert (live and (live.host, live.port)) == (port and ("127.0.0.1", port))


def test_record_command_on_a_foxglove_port_in_use_exits_2_in_one_line(
    tmp_path: Path, hub: BusSettings
) -> None:
    rig = Node(NodeSettings(name="rig", bus=hub))  # the hub the recorder connects to
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        cmd = [sys.executable, "-m", "rlrws.bus.recorder", "--run-id", hub.run_id]
        cmd += ["--endpoint", hub.endpoints[0], "--out", str(tmp_path / "x.mcap")]
        try:
            proc = subprocess.run(
                [*cmd, "--foxglove", str(port)], capture_output=True, text=True, timeout=60
            )
        finally:
            rig.close()
    assert proc.returncode == 2
    assert proc.stderr.startswith(f"rlrws-record: cannot serve Foxglove on 127.0.0.1:{port}: ")
    assert "in use" in proc.stderr and len(proc.stderr.strip().splitlines()) == 1


def test_the_recorder_starts_without_python_can() -> None:
    """A raw-only recorder (the rig's) never decodes a CAN frame: python-can, 30-40 ms of its
    start-up, is imported only by the decoding path; nor the Foxglove SDK, only by a recorder
    that serves a live view."""
    code = "import sys, rlrws.bus.recorder; print('can' in sys.modules, 'foxglove' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False False"
