"""The warner's two outputs: the JSON sample on `P/warner/warning` and the cluster CAN frame.

Both come from one WarningOutput so the display on the key and the display on CAN can never
disagree. A warning the shell could not compute (stale or missing inputs) is built here too,
with no colour, so nothing downstream can mistake it for a green.
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict
from typing import Any

from rlrws.bus.dbc import ClusterWarning
from rlrws.common.types import WarningOutput, WarningStatus

NO_COLOR = "none"
"""The colour of a warning that gives no advice (the DBC's `none`)."""

DBC_COLORS = frozenset({"green", "yellow", "red", NO_COLOR})


def no_advice(
    t_s: float, status: WarningStatus, algorithm: str, spat_stamp_s: float | None
) -> WarningOutput:
    """A warning cycle without a computed value: flagged by its status, never coloured."""
    return WarningOutput(
        t_s=t_s,
        value=0.0,
        color=NO_COLOR,
        diameter=0.0,
        advised_accel_mps2=0.0,
        status=status,
        algorithm=algorithm,
        solver="none",
        solver_status="not_run",
        solve_ms=0.0,
        spat_stamp_s=spat_stamp_s,
    )


def cluster_frame(out: WarningOutput) -> ClusterWarning:
    """The DBC view of a warning; a colour the DBC does not know is shown as none."""
    return ClusterWarning(
        value=out.value,
        advised_accel_mps2=out.advised_accel_mps2,
        diameter=out.diameter,
        color=out.color if out.color in DBC_COLORS else NO_COLOR,
        status=out.status,
        algorithm=out.algorithm,
    )


def _json_safe(value: Any) -> Any:
    """NaN and infinities are not JSON: they become null."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, list | tuple):
        return [_json_safe(v) for v in value]
    if isinstance(value, dict):
        return {k: _json_safe(v) for k, v in value.items()}
    return value


def warning_json(
    out: WarningOutput,
    reason: str,
    inputs_age_s: dict[str, float | None],
    counters: dict[str, int],
    diagnostics: dict[str, Any],
    graded: bool,
) -> bytes:
    """The `P/warner/warning` payload: the WarningOutput fields plus why, input ages, counters,
    and whether the value is graded (the warner's `WarnerPlugin.graded`)."""
    body = asdict(out)
    body["status"] = str(out.status)
    body.update(
        reason=reason,
        inputs=inputs_age_s,
        counters=counters,
        diagnostics=diagnostics,
        graded=graded,
    )
    return json.dumps(_json_safe(body), separators=(",", ":"), allow_nan=False).encode()
