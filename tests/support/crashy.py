"""Run functions for the fork server's tests: `module:function` names a fork can import."""

from __future__ import annotations

import os
import signal
import time
from pathlib import Path
from typing import Any

from hil.campaign.model import Kept
from hil.campaign.points import Point


def crash_once(point: Point, out_root: Path, _code: str, _kept: Kept) -> dict[str, Any]:
    """Killed on the first call for a point, a row on the second."""
    marker = out_root / f"crashed-{point.point_id}"
    if not marker.exists():
        marker.touch()
        os.kill(os.getpid(), signal.SIGKILL)
    return {"point_id": point.point_id, "status": "passed", "pid": os.getpid()}


def always_crash(_point: Point, _out_root: Path, _code: str, _kept: Kept) -> dict[str, Any]:
    os.kill(os.getpid(), signal.SIGSEGV)
    raise AssertionError("unreachable")


def report_pid(point: Point, _out_root: Path, _code: str, _kept: Kept) -> dict[str, Any]:
    return {
        "point_id": point.point_id,
        "status": "passed",
        "pid": os.getpid(),
        "ppid": os.getppid(),
    }


def run_point_warm_spawns(point: Point, out_root: Path, code: str, kept: Kept) -> dict[str, Any]:
    """The campaign's `run_point`, its row with what each zygote spawn started: the module,
    the process's parent, whether it leads its own session."""
    from hil.campaign.runner import run_point
    from hil.run import zygote

    spawned: list[dict[str, Any]] = []
    spawn = zygote.Zygote.spawn

    def counting(self: zygote.Zygote, module: str, *args: Any) -> zygote.ForkedProcess:
        proc = spawn(self, module, *args)
        stat = Path(f"/proc/{proc.pid}/stat").read_text().rsplit(")", 1)[1].split()
        spawned.append(
            {"module": module, "ppid": int(stat[1]), "sid": int(stat[3]), "pid": proc.pid}
        )
        return proc

    zygote.Zygote.spawn = counting  # type: ignore[method-assign]
    return {**run_point(point, out_root, code, kept), "spawned": spawned, "rig_pid": os.getpid()}


def report_lineage(point: Point, _out_root: Path, _code: str, _kept: Kept) -> dict[str, Any]:
    """`report_pid`, with the parent of the fork's server."""
    stat = Path(f"/proc/{os.getppid()}/stat").read_text().rsplit(")", 1)[1].split()
    return {**report_pid(point, _out_root, _code, _kept), "server_ppid": int(stat[1])}


def wait_to_be_stopped(point: Point, out_root: Path, _code: str, _kept: Kept) -> dict[str, Any]:
    """Say it started (its pid, in a file that appears whole: the test polls for it), then
    wait; a SIGTERM (a KeyboardInterrupt in a fork) is written down."""
    started = out_root / "started"
    started.with_suffix(".tmp").write_text(str(os.getpid()))
    started.with_suffix(".tmp").replace(started)
    try:
        time.sleep(60)
    except KeyboardInterrupt:
        (out_root / "stopped").touch()
        raise
    return {"point_id": point.point_id, "status": "passed"}
