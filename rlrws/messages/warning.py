"""The warner's `P/warner/warning` sample: one warning cycle, as the rig and any display read it.

The fields of `rlrws.common.types.WarningOutput` (what the warner shows) plus why it has that
value, the age of each input, the warner's counters and its diagnostics. The warner builds it
from its WarningOutput without re-validating; the rig parses every sample with it, so one that
lacks a field or carries a null where a number belongs is rejected naming the field.
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict
from typing import Any

from rlrws.common.types import WarningOutput, WarningStatus
from rlrws.messages.base import Message


class WarningMessage(Message):
    """One warning cycle. `graded`: the value is a graded warning (u in [-20, 100], the
    paper's warner), False for a step warning (warn or not, the baseline's); a warner that
    does not say is taken as graded. The plan's points are null where the plan is not a
    number (the JSON carries no NaN)."""

    t_s: float
    value: float
    color: str
    diameter: float
    advised_accel_mps2: float
    status: WarningStatus
    algorithm: str
    solver: str
    solver_status: str
    solve_ms: float
    spat_stamp_s: float | None = None
    plan_t_s: tuple[float | None, ...] = ()
    plan_u: tuple[float | None, ...] = ()
    plan_x_m: tuple[float | None, ...] = ()
    plan_v_mps: tuple[float | None, ...] = ()
    graded: bool = True
    reason: str = ""
    inputs: dict[str, float | None] = {}
    counters: dict[str, int] = {}
    diagnostics: dict[str, Any] = {}

    @classmethod
    def from_output(
        cls,
        out: WarningOutput,
        reason: str,
        inputs_age_s: dict[str, float | None],
        counters: dict[str, int],
        diagnostics: dict[str, Any],
        graded: bool,
    ) -> WarningMessage:
        """The sample of one cycle of the warner (its own values: not re-validated);
        `graded` is the warner's `WarnerPlugin.graded`."""
        return cls.model_construct(
            **asdict(out),
            graded=graded,
            reason=reason,
            inputs=inputs_age_s,
            counters=counters,
            diagnostics=diagnostics,
        )

    def to_json_bytes(self) -> bytes:
        """Compact JSON; NaN and infinities (a plan, a diagnostic) become null."""
        body = _json_safe(self.model_dump(mode="json"))
        return json.dumps(body, separators=(",", ":"), allow_nan=False).encode()


def _json_safe(value: Any) -> Any:
    """NaN and infinities are not JSON: they become null."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, list | tuple):
        return [_json_safe(v) for v in value]
    if isinstance(value, dict):
        return {k: _json_safe(v) for k, v in value.items()}
    return value
