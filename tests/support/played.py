"""A short run written up as the rig writes one up (`hil.writeup.run_report.finish_run`, judged
by the real oracle), whose warnings are one of each kind a report's player must show: each
colour band, a hold at the red, each status without advice, and a "degraded" warning that
still carries a colour and a green hold (a broken warner's), which no player may paint."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from hil.judge.metrics import RunInfo
from hil.scenarios.model import Check
from hil.sim.trajectory import TrajectoryRow, write_trajectory
from hil.sim.warning import ReceivedWarning
from hil.writeup.run_report import finish_run
from support.judged_rows import judge_rows
from support.received import received

KINDS: tuple[tuple[float, float, str, str, str, float], ...] = (
    # t_s, value, colour, status, reason, advised acceleration m/s²
    (0.0, 0.0, "none", "degraded", "stale: spat, map, gnss", 0.0),
    (1.0, 0.0, "none", "no_spat", "no SPaT for the lane", 0.0),
    (2.0, -20.0, "green", "ok", "ok", 1.0),
    (3.0, 35.0, "yellow", "ok", "ok", -1.75),
    (4.0, 80.0, "red", "ok", "ok", -4.0),
    (5.0, 100.0, "red", "ok", "ok", -5.0),
    (6.0, 40.0, "yellow", "degraded", "stale: spat", -2.0),
    (7.0, 10.0, "yellow", "ok", "ok; hold", 0.0),
    (8.0, 0.0, "none", "invalid_input", "ego speed is NaN", 0.0),
    (9.0, 0.0, "none", "passed", "ego past the stop bar", 0.0),
    (10.0, 5.0, "green", "ok", "ok; hold", 0.0),
)
"""The warnings, a second apart."""
RED_T_S = 5.0
HOLD_T_S = 7.0
FLAGGED_YELLOW_T_S = 6.0
GREEN_HOLD_T_S = 10.0


def played_warnings() -> list[ReceivedWarning]:
    return [
        received(t, value, color, status, reason=reason, advised_accel_mps2=accel)
        for t, value, color, status, reason, accel in KINDS
    ]


def played_rows() -> list[TrajectoryRow]:
    """12 s at 0.1 s: 15 m/s from -150 m braking at 1 m/s² from 3 s; green to 2 s, yellow to
    4 s, then red; a lead 30 m ahead."""
    rows, x, v = [], -150.0, 15.0
    for k in range(121):
        a = -1.0 if k >= 30 and v > 0.0 else 0.0
        if k:
            v = max(0.0, v + a * 0.1)
            x += v * 0.1
        signal = "G" if k < 20 else "Y" if k < 40 else "R"
        rows.append(TrajectoryRow(k / 10, x, v, a, signal, lead_x_m=x + 30.0, lead_v_mps=v))
    return rows


def write_played_run(out: Path, **options: Any) -> dict[str, Any]:
    """The run written up in `out` (`options`: `finish_run`'s); returns its metrics."""
    rows = played_rows()
    out.mkdir(parents=True, exist_ok=True)
    write_trajectory(out / "trajectory.csv", rows)
    info = RunInfo("single-red", "rlrws", "compliant", "lockstep", 1)
    checks = [Check(name="no violation", metric="red_light_violation", op="==", limit=False)]
    return finish_run(out, rows, played_warnings(), judge_rows(rows), info, checks, **options)
