"""Which constraints hold in one solve: the case logic of Section 3.2.3.

From the predicted trajectories and the SPaT timing:
- the ego is predicted to cross the bar while the light is not red: no red-light or terminal
  constraint, v_ref is the free-flow speed;
- otherwise the ego has to stop: x <= x_tl - v tau_tl at every red step, v_ref falls to zero
  before the bar (or d_min behind where a preceding vehicle that also stops will stop), and
  - without a preceding vehicle, or when that vehicle is predicted to clear, the terminal stop
    (v(t_f) = gamma_v, x(t_f) + gamma_x >= x_tl - d_tl) holds when the light is red at t_f and
    the ego, following v_ref, has stopped within d_tl of the bar by t_f;
  - when both have to stop, both spacing constraints and no terminal constraint;
  - when only the preceding vehicle clears, only the minimum spacing.
With a preceding vehicle the minimum spacing always holds; the maximum spacing holds while
the vehicle is within d_max (beyond it the ego is not following it).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from rlrws.core.types import Phase, PhaseEvent, SignalTiming, TrafficPrediction
from rlrws.mpc.problem import ProblemData
from rlrws.mpc.reference import reference_trajectory
from rlrws.mpc.schedule import HorizonStage
from rlrws.mpc.settings import MpcSettings

X_TL_M = 0.0
"""Positions are relative to the stop bar (rlrws.core.types)."""

GO_PHASES = (Phase.GREEN, Phase.YELLOW)
_NEXT_PHASE = {Phase.GREEN: Phase.RED, Phase.YELLOW: Phase.RED, Phase.RED: Phase.GREEN}
MIN_CROSSING_SPEED_MPS = 0.1
LEAD_STOP_DECEL_MPS2 = 2.0
"""Braking up to which a uniform stop behind a stopping lead keeps the minimum time gap."""
REFERENCE_STOPPED_MPS = 0.5
"""The terminal stop applies once the reference has stopped within d_tl by t_f: asking for
v(t_f) = 0 while the reference still rolls at t_f would brake harder than the stop needs."""


@dataclass(frozen=True, slots=True)
class PlanCase:
    """One solve's numbers plus the case decisions, kept for diagnostics."""

    data: ProblemData
    stage: HorizonStage
    n_steps: int
    ego_stops: bool
    lead_present: bool
    lead_clears: bool
    terminal: bool
    stop_x_m: float
    x_ref_m: np.ndarray


def planning_end_s(event: PhaseEvent) -> float | None:
    """When the MPC plans a phase to end, on the safe side of the SPaT's min/max/likely times:
    a green or yellow at its earliest given end (it may end at its min end), a red at its
    latest (it may last to its max end). None when no end is given (the phase lasts)."""
    ends = [
        t
        for t in (event.min_end_s, event.likely_end_s, event.max_end_s)
        if t is not None and math.isfinite(t)
    ]
    if not ends:
        return None
    return min(ends) if event.phase in GO_PHASES else max(ends)


def planning_phase(timing: SignalTiming, t_s: float) -> Phase:
    """Phase at t_s with the ends of `planning_end_s`; past the last known end the cycle goes
    on (green/yellow -> red -> green).

    A green or yellow whose successor is not given is assumed to end in red (the
    conservative side); an UNKNOWN phase is planned like a red.
    """
    last = Phase.UNKNOWN
    for event in timing.events:
        end_s = planning_end_s(event)
        if end_s is None or t_s < end_s:
            return event.phase
        last = event.phase
    return _NEXT_PHASE.get(last, Phase.UNKNOWN)


def stop_steps(timing: SignalTiming, t_s: np.ndarray) -> np.ndarray:
    """planning_phase(t) is not green/yellow, for an array of times (one pass per event)."""
    go = np.zeros(t_s.shape, dtype=bool)
    open_ = np.ones(t_s.shape, dtype=bool)
    last = Phase.UNKNOWN
    for event in timing.events:
        end_s = planning_end_s(event)
        here = open_ if end_s is None else open_ & (t_s < end_s)
        go |= here & (event.phase in GO_PHASES)
        open_ &= ~here
        last = event.phase
    go |= open_ & (_NEXT_PHASE.get(last, Phase.UNKNOWN) in GO_PHASES)
    return ~go


def crossing_time_s(times_s: np.ndarray, x_m: np.ndarray, v_mps: np.ndarray) -> float:
    """First time the trajectory reaches the bar, extrapolated at its last speed; inf if never."""
    at_bar = np.flatnonzero(x_m >= X_TL_M)
    if at_bar.size:
        i = int(at_bar[0])
        if i == 0:
            return float(times_s[0])
        share = (X_TL_M - x_m[i - 1]) / (x_m[i] - x_m[i - 1])
        return float(times_s[i - 1] + share * (times_s[i] - times_s[i - 1]))
    if v_mps[-1] < MIN_CROSSING_SPEED_MPS:
        return math.inf
    return float(times_s[-1] + (X_TL_M - x_m[-1]) / v_mps[-1])


def _stops_before_bar(timing: SignalTiming, crossing_s: float) -> bool:
    """Not predicted to cross at all, or predicted to cross when the light is not green/yellow."""
    return math.isinf(crossing_s) or planning_phase(timing, crossing_s) not in GO_PHASES


def _lead_stop_x_m(
    lead_x_m: np.ndarray, lead_v_mps: np.ndarray, sigma_end_m: float, settings: MpcSettings
) -> float:
    """Where the ego should stop behind a lead that stops before the bar: d_min (plus beta
    sigma) behind the lead's stop, plus the room that lets a uniform stop keep the time gap
    (gap >= d_min + h_min v holds along a stop braking at b when the extra room is
    b h_min^2 / 2). The lead's stop is estimated both from the lead's state now and
    from the end of its prediction (braking at the reference deceleration from there); the
    nearer one counts, so a prediction that lets a standing lead creep on is not trusted."""
    prm = settings.params
    b = 2.0 * settings.ref_decel_mps2
    from_now = lead_x_m[0] + max(lead_v_mps[0], 0.0) ** 2 / b
    from_end = lead_x_m[-1] + max(lead_v_mps[-1], 0.0) ** 2 / b
    headway_room_m = 0.5 * LEAD_STOP_DECEL_MPS2 * prm.h_min_s**2
    return min(X_TL_M, from_now, from_end) - prm.beta * sigma_end_m - prm.d_min_m - headway_room_m


def resample(times_s: np.ndarray, values: np.ndarray, t_s: np.ndarray, rate: float) -> np.ndarray:
    """Linear interpolation, extended past the end at `rate` per second (last speed)."""
    out = np.interp(t_s, times_s, values)
    beyond = t_s > times_s[-1]
    out[beyond] = values[-1] + rate * (t_s[beyond] - times_s[-1])
    return out


def plan_case(
    now_s: float,
    x0_m: float,
    v0_mps: float,
    a0_mps2: float,
    prediction: TrafficPrediction | None,
    timing: SignalTiming,
    stage: HorizonStage,
    n_steps: int,
    settings: MpcSettings,
) -> PlanCase:
    """Turn the situation into ProblemData for an N-step horizon."""
    prm = settings.params
    t_steps = now_s + prm.dt_s * np.arange(1, n_steps + 1)

    if prediction is not None:
        pred_t = prediction.times_s()
        ego_cross_s = crossing_time_s(pred_t, prediction.ego_x_m, prediction.ego_v_mps)
    else:
        ego_cross_s = now_s - x0_m / v0_mps if v0_mps > MIN_CROSSING_SPEED_MPS else math.inf
    ego_stops = _stops_before_bar(timing, ego_cross_s)

    inf = np.full(n_steps, np.inf)
    gap_min_ub, gap_max_lb = inf, -inf
    lead_present = lead_clears = False
    stop_x_m = X_TL_M - settings.stop_margin_m
    if prediction is not None and prediction.lead_x_m is not None:
        lead_present = True
        lead_v = prediction.lead_v_mps
        if lead_v is None:
            raise ValueError("prediction has lead_x_m but no lead_v_mps")
        sigma = prediction.lead_x_std_m
        if sigma is None:
            sigma = np.zeros_like(prediction.lead_x_m)
        lead_x = resample(pred_t, prediction.lead_x_m, t_steps, float(lead_v[-1]))
        margin = prm.beta * resample(pred_t, sigma, t_steps, 0.0)
        lead_clears = bool(prediction.lead_x_m[0] >= X_TL_M) or not _stops_before_bar(
            timing, crossing_time_s(pred_t, prediction.lead_x_m, lead_v)
        )
        gap_min_ub = lead_x - margin - prm.d_min_m
        following = float(prediction.lead_x_m[0]) - x0_m <= prm.d_max_m
        if following and not (lead_clears and ego_stops):
            gap_max_lb = lead_x + margin - prm.d_max_m
        if not lead_clears:
            stop_x_m = min(
                stop_x_m, _lead_stop_x_m(prediction.lead_x_m, lead_v, sigma[-1], settings)
            )

    stop = (stop_x_m, settings.ref_decel_mps2, settings.ref_blend_mps) if ego_stops else None
    x_ref, v_ref = reference_trajectory(x0_m, v0_mps, n_steps, prm.dt_s, settings.v_free_mps, stop)
    red_steps = stop_steps(timing, t_steps)
    red_ub = np.where(red_steps, X_TL_M, np.inf) if ego_stops else inf
    terminal = (
        ego_stops
        and (not lead_present or lead_clears)
        and bool(red_steps[-1])
        and float(x_ref[-1]) >= X_TL_M - stage.d_tl_m
        and float(v_ref[-1]) <= REFERENCE_STOPPED_MPS
    )
    data = ProblemData(
        x0_m=x0_m,
        v0_mps=v0_mps,
        a_prev_mps2=a0_mps2,
        v_ref_mps=v_ref,
        red_ub_m=red_ub,
        gap_min_ub_m=gap_min_ub,
        gap_max_lb_m=gap_max_lb,
        terminal_stop=terminal,
        terminal_x_lb_m=X_TL_M - stage.d_tl_m if terminal else -np.inf,
    )
    return PlanCase(
        data=data,
        stage=stage,
        n_steps=n_steps,
        ego_stops=ego_stops,
        lead_present=lead_present,
        lead_clears=lead_clears,
        terminal=terminal,
        stop_x_m=stop_x_m,
        x_ref_m=x_ref,
    )
