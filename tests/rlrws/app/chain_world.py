"""The small world the process tests run the three processes in (not a test module).

One northbound approach with its stop bar 10 m south of the reference point; group 2 red
for the whole run; the ego 300 m before the bar at t = 0 closing at 5 m/s behind a connected
lead 40 m ahead. Payloads are the rig's truth JSON and the world geometry file.
"""

from __future__ import annotations

import json
import subprocess
import sys
import threading
from dataclasses import dataclass, field
from datetime import datetime
from pathlib import Path
from typing import Any

from rlrws.bus import BusSettings, Envelope, Node, NodeSettings, keys

REF = (44.7474, -93.3988)
M_PER_DEG_LAT = 111_132.0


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


PROCESSES = {"rsu-sim": "rsu_sim.main", "obu-sim": "obu_sim.main", "rlrws-warner": "rlrws.app.main"}
"""Node name -> module of the three processes (started with `python -m`)."""


@dataclass
class Chain:
    """The stand-in rig's view of a run: its hub node, what it heard, the child processes."""

    node: Node
    hub: BusSettings
    procs: dict[str, subprocess.Popen[bytes]] = field(default_factory=dict)
    logs: dict[str, Path] = field(default_factory=dict)
    warnings: list[dict[str, Any]] = field(default_factory=list)
    status: dict[str, dict[str, Any]] = field(default_factory=dict)
    lock: threading.Lock = field(default_factory=threading.Lock)

    def log(self, name: str) -> str:
        return self.logs[name].read_text(errors="replace")[-3000:]

    def last_warning(self) -> dict[str, Any]:
        with self.lock:
            return self.warnings[-1]

    def dead(self) -> str | None:
        """The first child that exited, with its log, or None."""
        for name, proc in self.procs.items():
            if proc.poll() is not None:
                return f"{name} exited ({proc.returncode}):\n{self.log(name)}"
        return None

    def kill(self) -> None:
        for proc in self.procs.values():
            if proc.poll() is None:
                proc.kill()
                proc.wait()


def start_chain(
    tmp: Path, node_settings: NodeSettings, utc_epoch: datetime, epoch_unix_s: float = 0.0
) -> Chain:
    """The rig node (from `node_settings`, a hub) listening to warnings and heartbeats, and the
    three processes started with configs in `tmp` connecting to it, in the same time mode."""
    (tmp / "geometry.json").write_text(json.dumps(geometry()))
    node = Node(node_settings)
    chain = Chain(node, node_settings.bus)

    def on_warning(payload: bytes, _meta: Envelope) -> None:
        with chain.lock:
            chain.warnings.append(json.loads(payload))

    def on_status(payload: bytes, _meta: Envelope) -> None:
        body = json.loads(payload)
        with chain.lock:
            chain.status[body["name"]] = body

    node.subscribe(keys.WARNER_WARNING, on_warning)
    node.subscribe(keys.NODE_STATUS_ALL, on_status)
    for name, module in PROCESSES.items():
        config: dict[str, Any] = {
            "node": {
                "name": name,
                "time_mode": node_settings.time_mode,
                "utc_epoch": utc_epoch.isoformat(),
                "epoch_unix_s": epoch_unix_s,
                "bus": {"run_id": chain.hub.run_id, "endpoints": chain.hub.endpoints},
            }
        }
        if name != "rlrws-warner":
            config["geometry_file"] = str(tmp / "geometry.json")
        if name == "rsu-sim":
            config["air"] = {"latency_s": 0.15}
        path = tmp / f"{name}.json"
        path.write_text(json.dumps(config))
        chain.logs[name] = tmp / f"{name}.log"
        with chain.logs[name].open("wb") as log:
            chain.procs[name] = subprocess.Popen(
                [sys.executable, "-m", module, "--config", str(path)],
                stdout=log,
                stderr=subprocess.STDOUT,
            )
    return chain
