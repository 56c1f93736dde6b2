"""Synthetic warnings as the rig receives them (`hil.sim.warning.ReceivedWarning`): every
field a test does not name has a neutral value, created and arrived at its `t_s`."""

from __future__ import annotations

import math
from typing import Any

from hil.sim.warning import ReceivedWarning
from rlrws.common.display import NO_COLOR, NO_CUE, warning_cue
from rlrws.common.types import WarningStatus


def received(
    t_s: float,
    value: float,
    color: str,
    status: str = "ok",
    spat_stamp_s: float | None = None,
    solve_ms: float = 0.0,
    **fields: Any,
) -> ReceivedWarning:
    """A warning of `value` and `color` decided at `t_s`; `fields`: any other of the view's
    (`diameter` the one `warning_cue` gives `value`, 0 for colour "none" or a value that is
    not a number; `advised_accel_mps2` -value / 20, `algorithm` "any-warner", `graded` True,
    `created_s` and `arrived_s` `t_s`, `reason` "" by default)."""
    cue = NO_CUE if color == NO_COLOR or not math.isfinite(value) else warning_cue(value)
    base: dict[str, Any] = {
        "diameter": cue.diameter,
        "advised_accel_mps2": -value / 20,
        "algorithm": "any-warner",
        "graded": True,
        "created_s": t_s,
        "arrived_s": t_s,
    }
    return ReceivedWarning(
        t_s=t_s,
        value=value,
        color=color,
        status=WarningStatus(status),
        spat_stamp_s=spat_stamp_s,
        solve_ms=solve_ms,
        **(base | fields),
    )
