"""Run functions for the fork server's tests: `module:function` names a fork can import."""

from __future__ import annotations

import os
import signal
from pathlib import Path
from typing import Any

from hil.campaign.points import Point


def crash_once(point: Point, out_root: Path, _code: str, _keep: bool) -> dict[str, Any]:
    """Killed on the first call for a point, a row on the second."""
    marker = out_root / f"crashed-{point.point_id}"
    if not marker.exists():
        marker.touch()
        os.kill(os.getpid(), signal.SIGKILL)
    return {"point_id": point.point_id, "status": "passed", "pid": os.getpid()}


def always_crash(_point: Point, _out_root: Path, _code: str, _keep: bool) -> dict[str, Any]:
    os.kill(os.getpid(), signal.SIGSEGV)
    raise AssertionError("unreachable")


def report_pid(point: Point, _out_root: Path, _code: str, _keep: bool) -> dict[str, Any]:
    return {
        "point_id": point.point_id,
        "status": "passed",
        "pid": os.getpid(),
        "ppid": os.getppid(),
    }
