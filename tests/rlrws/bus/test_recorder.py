"""The recorder: a lockstep participant in-process, and the rlrws-record command."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import can
import pytest
from mcap.reader import make_reader

from rlrws.bus.can_zenoh import encode_can_frame
from rlrws.bus.config import BusSettings
from rlrws.bus.coordinator import LockstepCoordinator
from rlrws.bus.link import LinkSettings
from rlrws.bus.node import Node, NodeSettings
from rlrws.bus.recorder import Recorder, RecorderSettings

pytestmark = pytest.mark.timeout(60)


def _spat_frame() -> bytes:
    from datetime import UTC, datetime

    from rlrws.j2735 import encode_frame
    from rlrws.j2735.examples import rig_spat

    return encode_frame(rig_spat(datetime(2026, 6, 1, 12, tzinfo=UTC)))


def _read(path: Path) -> list[tuple[str, dict[str, str], int, int, bytes]]:
    with path.open("rb") as stream:
        reader = make_reader(stream)
        return [
            (channel.topic, dict(channel.metadata), msg.publish_time, msg.log_time, msg.data)
            for _schema, channel, msg in reader.iter_messages(log_time_order=False)
        ]


def test_lockstep_recording_has_exact_times_and_decoded_channels(
    tmp_path: Path, hub: BusSettings
) -> None:
    rig = Node(NodeSettings(name="rig", bus=hub, time_mode="lockstep"))
    rsu = Node(NodeSettings(name="rsu", bus=hub.connecting(), time_mode="lockstep"))
    spat = _spat_frame()
    air = rsu.publisher("v2x/air", LinkSettings(latency_s=0.150))
    can_pub = rsu.publisher("can/vehicle")
    rsu.subscribe("truth/signal", lambda _p, _m: (air.put(spat), air.put(b"\xff\x00junk")))
    frame = can.Message(arbitration_id=0x123, data=[1, 2], is_extended_id=False)
    rsu.timer(0.5, lambda now_s: can_pub.put(encode_can_frame(frame)))
    out = tmp_path / "run.mcap"
    node = NodeSettings(name="recorder", bus=hub.connecting(), time_mode="lockstep")
    recorder = Recorder(RecorderSettings(node=node, out=out))
    threads = [threading.Thread(target=n, daemon=True) for n in (rsu.run, recorder.run)]
    for thread in threads:
        thread.start()
    truth = rig.publisher("truth/signal")
    coordinator = LockstepCoordinator(rig, ["rsu", "recorder"])
    try:
        coordinator.wait_ready(10)
        for k in range(1, 11):
            truth.put(json.dumps({"k": k}).encode(), created_s=k * 0.1)
            coordinator.advance_to(k * 0.1)
    finally:
        coordinator.close()
        rsu.stop()
        recorder.stop()
        for thread in threads:
            thread.join(5)
        rig.close()
    records = _read(out)
    prefix = hub.prefix
    air_raw = [r for r in records if r[0] == f"{prefix}/v2x/air"]
    assert len(air_raw) == 2 * 8  # truth after t=0.85 is still in the air at t=1.0
    for _topic, meta, publish_ns, log_ns, _data in air_raw:
        assert meta == {"publisher": "rsu", "key": "v2x/air"}
        assert log_ns - publish_ns in (150_000_000, 150_000_001, 149_999_999)
    assert {r[4] for r in air_raw} == {spat, b"\xff\x00junk"}
    decoded = [json.loads(r[4]) for r in records if r[0] == f"{prefix}/v2x/air.json"]
    good = [d for d in decoded if d["decoder"] == "j2735"]
    bad = [d for d in decoded if d["decoder"] == "hex"]
    assert len(good) == len(bad) == 8
    assert "SPAT" in good[0]["message"]["value"]
    assert bad[0]["message"] == "ff006a756e6b" and bad[0]["error"]
    truths = [json.loads(r[4]) for r in records if r[0] == f"{prefix}/truth/signal.json"]
    assert [t["message"]["k"] for t in truths] == list(range(1, 11))
    assert all(t["created_s"] == t["deliver_at_s"] for t in truths)
    cans = [json.loads(r[4]) for r in records if r[0] == f"{prefix}/can/vehicle.json"]
    assert [c["message"]["arbitration_id"] for c in cans] == [0x123, 0x123, 0x123]  # 0, .5, 1
    truth_logs = [r[3] for r in records if r[0] == f"{prefix}/truth/signal"]
    assert truth_logs == [round(k * 0.1 * 1e9) for k in range(1, 11)]


def test_record_command_runs_alone_and_stops_on_sigterm(tmp_path: Path, hub: BusSettings) -> None:
    rig = Node(NodeSettings(name="rig", bus=hub))
    recorder_up = threading.Event()
    rig.subscribe("node/recorder/status", lambda _p, _m: recorder_up.set())
    warning = rig.publisher("warner/warning")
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
            warning.put(b'{"value": 12.5}')
            probe.put(b"not json")
        time.sleep(0.5)
        proc.send_signal(signal.SIGTERM)
        assert proc.wait(timeout=10) == 0, proc.stdout.read() if proc.stdout else ""
        records = _read(out)
        warnings = [json.loads(r[4]) for r in records if r[0].endswith("warner/warning.json")]
        assert [w["message"] for w in warnings] == [{"value": 12.5}] * 3
        probes = [json.loads(r[4]) for r in records if r[0].endswith("/probe.json")]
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
