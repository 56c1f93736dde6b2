"""The three processes as a user starts them: rsu-sim, obu-sim and rlrws-warner on one hub.

A stand-in rig (a hub node in this test) publishes signal and vehicle truth on the wall clock.
The tests run in file order on one chain: the warner warns from what the simulators emit;
garbage on every warner input key is counted and changes nothing; a SPaT that stops
arriving turns the warner `degraded`; every process stops cleanly on SIGTERM.
Waiting is bounded by deadlines; nothing passes or fails on a timing.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import pytest
import zenoh

from rlrws.bus import BusSettings, Envelope, Node, NodeSettings, keys, open_session
from rlrws.bus.bench import free_port

T0 = datetime(2026, 12, 31, 23, 59, 57, tzinfo=UTC)  # hour and year roll over at t = 3 s
REF = (44.7474, -93.3988)
M_PER_DEG_LAT = 111_132.0
PROCESSES = {"rsu-sim": "rsu_sim.main", "obu-sim": "obu_sim.main", "rlrws-warner": "rlrws.app.main"}
WAIT_S = 60.0  # generous: three interpreters start on two cores


def lat_south(m: float) -> float:
    return REF[0] - m / M_PER_DEG_LAT


def geometry() -> dict[str, Any]:
    """One northbound ingress lane (stop bar 10 m south of the reference), one egress lane."""
    return {
        "intersection_id": 1821,
        "ref_lat_deg": REF[0],
        "ref_lon_deg": REF[1],
        "ingress": [
            {
                "map_lane_id": 1,
                "approach_id": 1,
                "width_m": 3.6,
                "nodes_latlon": [[lat_south(10.0), REF[1]], [lat_south(700.0), REF[1]]],
                "links": [{"egress_map_lane_id": 15, "signal_group": 2}],
            }
        ],
        "egress": [
            {
                "map_lane_id": 15,
                "approach_id": 3,
                "width_m": 3.6,
                "nodes_latlon": [[lat_south(-10.0), REF[1]], [lat_south(-300.0), REF[1]]],
            }
        ],
    }


def signal_truth(t_s: float) -> bytes:
    """Group 2 red until t = 600 s."""
    group = {"state": "R", "min_end_s": 600.0, "max_end_s": 600.0, "likely_end_s": 600.0}
    return json.dumps({"t_s": t_s, "signal_groups": {"2": group}}).encode()


def vehicles_truth(t_s: float) -> bytes:
    """The ego 300 m before the bar at t = 0, closing at 5 m/s; a connected lead 40 m ahead."""
    ego_m = max(20.0, 310.0 - 5.0 * t_s)

    def vehicle(vid: str, south_m: float, connected: bool) -> dict[str, Any]:
        return {
            "id": vid,
            "connected": connected,
            "lat_deg": lat_south(south_m),
            "lon_deg": REF[1],
            "heading_deg": 0.0,
            "speed_mps": 5.0,
            "accel_mps2": 0.0,
            "length_m": 5.0,
        }

    ego = vehicle("ego", ego_m, connected=True)
    lead = vehicle("cv1", ego_m - 45.0, connected=True)
    return json.dumps(
        {
            "t_s": t_s,
            "ego_id": "ego",
            "ego": ego,
            "lead": {"id": "cv1", "gap_m": 40.0, "speed_mps": 5.0},
            "vehicles": [ego, lead],
        }
    ).encode()


@dataclass
class Rig:
    """The stand-in rig: hub node, truth publishers, what it heard, the child processes."""

    node: Node
    hub: BusSettings
    epoch_unix_s: float
    procs: dict[str, subprocess.Popen[bytes]]
    logs: dict[str, Path]
    warnings: list[dict[str, Any]] = field(default_factory=list)
    status: dict[str, dict[str, Any]] = field(default_factory=dict)
    send_signal_truth: bool = True
    stop: threading.Event = field(default_factory=threading.Event)
    lock: threading.Lock = field(default_factory=threading.Lock)

    def wait_for(self, what: str, cond: Callable[[], bool]) -> None:
        deadline = time.monotonic() + WAIT_S
        while time.monotonic() < deadline:
            with self.lock:
                if cond():
                    return
            for name, proc in self.procs.items():
                if proc.poll() is not None:
                    pytest.fail(f"{name} exited ({proc.returncode}):\n{self.log(name)}")
            time.sleep(0.05)
        pytest.fail(f"timed out waiting for {what}; warner log:\n{self.log('rlrws-warner')}")

    def log(self, name: str) -> str:
        return self.logs[name].read_text(errors="replace")[-3000:]

    def last_warning(self) -> dict[str, Any]:
        with self.lock:
            return self.warnings[-1]


def write_config(tmp: Path, name: str, rig_hub: BusSettings, epoch_unix_s: float) -> Path:
    node = {
        "name": name,
        "time_mode": "realtime",
        "utc_epoch": T0.isoformat(),
        "epoch_unix_s": epoch_unix_s,
        "bus": {"run_id": rig_hub.run_id, "endpoints": rig_hub.endpoints},
    }
    body: dict[str, Any] = {"node": node}
    if name in ("rsu-sim", "obu-sim"):
        body["geometry_file"] = str(tmp / "geometry.json")
    if name == "rsu-sim":
        body["air"] = {"latency_s": 0.15}
    path = tmp / f"{name}.json"
    path.write_text(json.dumps(body))
    return path


@pytest.fixture(scope="module")
def rig(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Rig]:
    tmp = tmp_path_factory.mktemp("chain")
    (tmp / "geometry.json").write_text(json.dumps(geometry()))
    hub = BusSettings.hub(f"chain{os.getpid()}", free_port())
    epoch = time.time()
    node = Node(NodeSettings(name="rig", bus=hub, utc_epoch=T0, epoch_unix_s=epoch))
    procs: dict[str, subprocess.Popen[bytes]] = {}
    logs = {name: tmp / f"{name}.log" for name in PROCESSES}
    r = Rig(node, hub, epoch, procs, logs)

    def on_warning(payload: bytes, _meta: Envelope) -> None:
        with r.lock:
            r.warnings.append(json.loads(payload))

    def on_status(payload: bytes, _meta: Envelope) -> None:
        body = json.loads(payload)
        with r.lock:
            r.status[body["name"]] = body

    node.subscribe(keys.WARNER_WARNING, on_warning)
    node.subscribe(keys.NODE_STATUS_ALL, on_status)
    pub_signal = node.publisher(keys.TRUTH_SIGNAL)
    pub_vehicles = node.publisher(keys.TRUTH_VEHICLES)
    runner = threading.Thread(target=node.run, daemon=True)
    runner.start()

    def publish_truth() -> None:
        while not r.stop.wait(0.1):
            t_s = node.clock.now_s()
            if r.send_signal_truth:
                pub_signal.put(signal_truth(t_s), created_s=t_s)
            pub_vehicles.put(vehicles_truth(t_s), created_s=t_s)

    publisher = threading.Thread(target=publish_truth, daemon=True)
    publisher.start()
    for name, module in PROCESSES.items():
        config = write_config(tmp, name, hub, epoch)
        with logs[name].open("wb") as log:
            procs[name] = subprocess.Popen(
                [sys.executable, "-m", module, "--config", str(config)],
                stdout=log,
                stderr=subprocess.STDOUT,
            )
    try:
        yield r
    finally:
        r.stop.set()
        for proc in procs.values():
            if proc.poll() is None:
                proc.kill()
                proc.wait()
        node.stop()
        runner.join(5.0)
        publisher.join(5.0)


def test_the_warner_warns_from_what_the_simulators_emit(rig: Rig) -> None:
    rig.wait_for(
        "a warning with advice",
        lambda: bool(rig.warnings) and rig.warnings[-1]["status"] in ("ok", "fallback"),
    )
    w = rig.last_warning()
    assert w["algorithm"] == "rlrws"
    assert w["diagnostics"]["lane_id"] == 1 and w["diagnostics"]["signal_group"] == 2
    assert w["diagnostics"]["phase_now"] == "R"
    assert w["inputs"]["spat"] is not None and w["inputs"]["can"] is not None
    assert w["counters"]["v2x.decoded"] > 0 and w["counters"]["can.decoded"] > 0
    rig.wait_for("every node's heartbeat", lambda: set(PROCESSES) <= set(rig.status))


def test_garbage_on_every_input_key_is_counted_and_the_warner_keeps_running(rig: Rig) -> None:
    before = rig.last_warning()["counters"]
    pubs = {k: rig.node.publisher(k) for k in (keys.OBU_V2X, keys.OBU_GNSS, keys.can("vehicle"))}
    raw: zenoh.Session = open_session(rig.hub.connecting())
    try:
        garbage = [b"", b"\x00", b"\xff" * 9, b"\x30\x14" * 200]
        for payload in garbage:
            for key, pub in pubs.items():
                pub.put(payload)
                raw.put(f"{rig.hub.prefix}/{key}", payload)  # and without an envelope
    finally:
        raw.close()

    def counted() -> bool:
        c = rig.warnings[-1]["counters"]
        return all(
            c.get(f"{k}.rejected", 0) >= before.get(f"{k}.rejected", 0) + len(garbage)
            for k in ("v2x", "gnss", "can")
        )

    rig.wait_for("the garbage to be counted", counted)
    n = len(rig.warnings)
    rig.wait_for("two more warnings", lambda: len(rig.warnings) >= n + 2)
    assert rig.last_warning()["status"] in ("ok", "fallback")
    assert rig.procs["rlrws-warner"].poll() is None
    rig.wait_for(
        "the warner's malformed count",
        lambda: rig.status["rlrws-warner"]["counters"]["malformed"] >= len(garbage) * 3,
    )


def test_a_stale_spat_turns_the_warner_degraded(rig: Rig) -> None:
    rig.send_signal_truth = False  # the controller goes quiet: the RSU withholds SPaT
    rig.wait_for("a degraded warning", lambda: rig.warnings[-1]["status"] == "degraded")
    w = rig.last_warning()
    assert "spat" in w["reason"] and w["inputs"]["spat"] > 1.0
    assert w["color"] == "none"  # never a stale green
    rig.wait_for(
        "the warner's degraded heartbeat", lambda: rig.status["rlrws-warner"]["state"] == "degraded"
    )
    rig.send_signal_truth = True
    rig.wait_for("recovery", lambda: rig.warnings[-1]["status"] in ("ok", "fallback"))


@pytest.mark.parametrize("name", list(PROCESSES))
def test_each_process_stops_cleanly_on_sigterm(rig: Rig, name: str) -> None:
    proc = rig.procs[name]
    proc.send_signal(signal.SIGTERM)
    try:
        code = proc.wait(timeout=WAIT_S)
    except subprocess.TimeoutExpired:
        pytest.fail(f"{name} ignored SIGTERM:\n{rig.log(name)}")
    assert code == 0, rig.log(name)
    assert "Traceback" not in rig.log(name)
    rig.wait_for(f"{name} saying stopping", lambda: rig.status[name]["state"] == "stopping")
