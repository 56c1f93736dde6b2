"""The single-stage baseline warner of Section 5.1 (Gelbal et al. 2020).

It warns when the time the ego needs to reach the stop bar at its current speed,
t_veh = d_int / v_veh, exceeds the remaining green-plus-yellow time t_rem before the red
onset. The output is a step: value 100 while warning, 0 otherwise, which is what the paper's
figures show for the baseline. It advises a fixed comfortable deceleration while warning
(the baseline has no model of how hard to brake).

Addition to Gelbal's rule (it is silent about a car at rest, where t_veh = d / v is
infinite and would warn for ever, also on green, so a driver following it never drives
off): an ego slower than `stopped_below_mps` is warned while its light is red or yellow and
not warned once it is green.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from rlrws.common.params import BaselineSettings
from rlrws.common.types import Phase, SignalTiming, VehicleState

WARNING_VALUE = 100.0
"""The step height: full-scale warning, as in the paper's baseline traces."""


@dataclass(frozen=True, slots=True)
class BaselineDecision:
    """t_rem_s is None when the timing cannot tell when the red starts (no advice possible)."""

    warn: bool
    t_veh_s: float
    t_rem_s: float | None
    value: float
    advised_accel_mps2: float


def remaining_go_time_s(timing: SignalTiming, now_s: float) -> float | None:
    """Green plus yellow time left before the red onset, from the event chain.

    0 when red now. When the chain ends on a green or yellow with a known end, the red is
    taken to start there (what follows green/yellow is red); None when an end is unknown.
    """
    onset_s = None
    for event in timing.events:
        end_s = event.end_s()
        if end_s is not None and end_s <= now_s:
            continue  # already over
        if event.phase is Phase.RED:
            onset_s = now_s if onset_s is None else onset_s
            return max(onset_s - now_s, 0.0)
        if event.phase is Phase.UNKNOWN or end_s is None:
            return None
        onset_s = end_s
    return None if onset_s is None else onset_s - now_s


def baseline_decision(
    now_s: float, ego: VehicleState, timing: SignalTiming, settings: BaselineSettings
) -> BaselineDecision:
    """Gelbal's rule for an ego before the bar (x_m < 0); the caller handles passed/invalid."""
    d_int_m = -ego.x_m
    t_veh_s = d_int_m / ego.v_mps if ego.v_mps > 0 else math.inf
    t_rem_s = remaining_go_time_s(timing, now_s)
    if ego.v_mps < settings.stopped_below_mps:
        warn = t_rem_s is not None and timing.phase_at(now_s) is not Phase.GREEN
    else:
        warn = t_rem_s is not None and t_veh_s > t_rem_s
    return BaselineDecision(
        warn=warn,
        t_veh_s=t_veh_s,
        t_rem_s=t_rem_s,
        value=WARNING_VALUE if warn else 0.0,
        advised_accel_mps2=-settings.decel_mps2 if warn else 0.0,
    )
