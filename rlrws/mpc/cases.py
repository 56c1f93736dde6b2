"""Which constraints hold in one solve: the case logic of Section 3.2.3.

From the predicted trajectories and the SPaT timing, for the first red at or after now
(`red_interval`: its onset, now if red now, and its end):
- the ego is predicted to have crossed the bar at the red onset: no red-light or terminal
  constraint, v_ref is the free-flow speed;
- otherwise the red-light constraint x <= x_tl - v tau_tl holds at every step of that red,
  and the ego has to stop when it could reach the bar before the red ends (`has_to_stop`).
  Then v_ref falls to zero before the bar (or d_min behind where a preceding vehicle that
  also stops will stop), and
  - without a preceding vehicle, or when that vehicle is predicted to clear, the terminal stop
    (v(t_f) = gamma_v, x(t_f) + gamma_x >= x_tl - d_tl) holds when the light is red at t_f and
    the ego, following v_ref, has stopped within d_tl of the bar by t_f;
  - when both have to stop, both spacing constraints and no terminal constraint;
  - when only the preceding vehicle clears, only the minimum spacing.
With a preceding vehicle the minimum spacing always holds; the maximum spacing holds while
the vehicle is within d_max (beyond it the ego is not following it), and for an ego that has
to stop it never asks for more than the ego's stop reference (x(t) >= min(x_lead - d_max,
x_ref(t))): the lead's trajectory is its prediction, which rolls on at the lead's speed also
when the case logic has it stop for the red, and keeping up with it would take accelerating
now and a hard stop later. The stop reference never speeds up, so a plan that has to stop is
never asked to accelerate by the spacing constraints.

Deviation from the paper's wording ("whether the ego vehicle will cross the stop bar as the
traffic signal turns red"), made explicit: a vehicle before the bar at the onset is asked to
stop only if it can get to the bar while it is still red, judged by its earliest arrival
(accelerating at a_max to the free-flow speed), not by its predicted crossing time. The PW
prediction brings a vehicle nearing a red to a creep in the red cell, so its predicted
crossing, extrapolated past the horizon, falls after the red ends, and a stopped vehicle
never crosses at all: testing that crossing against the signal released a slowed or stopped
ego (and took a waiting lead for one that clears) in the middle of the red. The predicted
position is still what decides whether a vehicle clears before the onset (the red cell does
not act before it), which is where the prediction matters (a slower platoon ahead).
The red-light constraint is kept over the red also when no stop is needed (it is inactive
there): no plan may cross on red, whatever the case logic concluded. It holds only for an ego
before the bar at the onset, so a pass the prediction gets past the bar in time but the plan
does not is set up again from the plan's own position at the onset (`plan_x_onset_m`, see
`rlrws.mpc.warning`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from rlrws.common.params import MpcParams
from rlrws.common.types import X_TL_M, Phase, PhaseEvent, SignalTiming, TrafficPrediction
from rlrws.core.red_entry import GO_PHASES
from rlrws.mpc.problem import ProblemData
from rlrws.mpc.reference import reference_trajectory
from rlrws.mpc.schedule import HorizonStage
from rlrws.mpc.settings import MpcSettings

_NEXT_PHASE = {Phase.GREEN: Phase.RED, Phase.YELLOW: Phase.RED, Phase.RED: Phase.GREEN}
LEAD_STOP_DECEL_MPS2 = 2.0
"""Braking up to which a uniform stop behind a stopping lead keeps the minimum time gap."""
SPACING_RECOVERY_S = 5.0
"""Time over which a minimum-spacing deficit present now is to be won back."""
LEAD_ACCEL_MPS2 = 1.0
"""The fastest a lead is expected to gain speed (a comfortable acceleration)."""
STANDING_MPS = 0.5
"""A lead slower than this and not braking is standing: it stops where it is."""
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
    red: tuple[float, float] | None
    """(onset, end) of the red planned against (`red_interval`), None when none follows."""
    x_onset_m: float
    """Where the ego is taken to be at the red onset (the prediction's, bounded by the lead's
    and by `plan_x_onset_m`): at or past the bar, it clears before the red."""


def planning_end_s(event: PhaseEvent) -> float | None:
    """When the MPC plans a phase to end, on the safe side of the SPaT's min/max/likely times:
    a green or yellow at its earliest given end (it may end at its min end), a red at its
    latest (it may last to its max end). None when no end is given (the phase lasts), and
    for a red with neither a max nor a likely end (its end is unknown, `PhaseEvent.end_s`)."""
    if event.phase is Phase.RED and event.max_end_s is None and event.likely_end_s is None:
        return None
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


def red_interval(timing: SignalTiming, now_s: float) -> tuple[float, float] | None:
    """(onset, end) of the first stop interval (planning phase not green/yellow) at or after
    now_s, with the ends of `planning_end_s`; onset is now_s when it is red now, end is inf
    when the red's end is not known. None when no red follows (a green of unknown end)."""
    onset: float | None = None
    start_s = now_s
    last = Phase.UNKNOWN
    for event in timing.events:
        end_s = planning_end_s(event)
        if end_s is not None and end_s <= now_s:
            last = event.phase
            continue  # already over
        stop = event.phase not in GO_PHASES
        if stop and onset is None:
            onset = max(start_s, now_s)
        elif not stop and onset is not None:
            return onset, start_s
        if end_s is None:
            return None if onset is None else (onset, math.inf)
        start_s, last = end_s, event.phase
    follows_go = _NEXT_PHASE.get(last, Phase.UNKNOWN) in GO_PHASES
    if onset is not None:
        return (onset, start_s) if follows_go else (onset, math.inf)
    return None if follows_go else (start_s, math.inf)


def position_at_s(times_s: np.ndarray, x_m: np.ndarray, v_mps: np.ndarray, t_s: float) -> float:
    """A trajectory's position at t_s; before it starts its first position, past its end
    extrapolated at its last speed."""
    if t_s <= times_s[-1]:
        return float(np.interp(t_s, times_s, x_m))
    return float(x_m[-1] + max(float(v_mps[-1]), 0.0) * (t_s - times_s[-1]))


def earliest_arrival_s(x0_m: float, v0_mps: float, accel_mps2: float, v_cap_mps: float) -> float:
    """Soonest time from now a vehicle at x0 with speed v0 can reach the bar: accelerating at
    accel_mps2 up to max(v0, v_cap). The lower bound on its arrival that a stopped or slowed
    vehicle needs: extrapolating its speed would say it never arrives."""
    d = X_TL_M - x0_m
    if d <= 0.0:
        return 0.0
    v0 = max(v0_mps, 0.0)
    v_top = max(v0, v_cap_mps)
    t_acc = (v_top - v0) / accel_mps2
    d_acc = v0 * t_acc + 0.5 * accel_mps2 * t_acc**2
    if d >= d_acc:
        return t_acc + (d - d_acc) / v_top
    return (-v0 + math.sqrt(v0 * v0 + 2.0 * accel_mps2 * d)) / accel_mps2


def has_to_stop(
    red: tuple[float, float] | None, now_s: float, x_at_onset_m: float, arrival_lb_s: float
) -> bool:
    """The case test of Section 3.2.3: a vehicle has to stop for the red when it is still
    before the bar at the red onset (predicted; its position now when it is red now) and it
    can reach the bar before the red ends (`arrival_lb_s`, seconds from now, a lower bound
    on its arrival). A red that ends before the vehicle can get there asks for no stop."""
    if red is None:
        return False
    _, end_s = red
    return x_at_onset_m < X_TL_M and now_s + arrival_lb_s < end_s


def _lead_stop_x_m(
    lead_x_m: np.ndarray,
    lead_v_mps: np.ndarray,
    sigma_end_m: float,
    lead_decel_mps2: float,
    settings: MpcSettings,
) -> float:
    """Where the ego should stop behind a lead that stops before the bar: d_min behind the
    lead's stop, plus the room that lets a uniform stop keep the time gap (gap >= d_min +
    h_min v holds along a stop braking at b when the extra room is b h_min^2 / 2). The
    nearest of three estimates of the lead's stop counts:
    - the bar (a lead that stops for the red stops before it);
    - from its measured state now, braking at the deceleration it was seen braking at
      (`lead_decel_mps2`; a standing lead stands): a lead that brakes for a queue the warner
      cannot see stops well before the bar, and only its braking tells. Measured, so no
      sigma margin (a standing lead's stop does not move with the prediction's uncertainty);
      a cruising lead gives no estimate here;
    - from the end of its prediction, braking at the reference deceleration from there, beta
      sigma closer (a prediction that lets a standing lead creep on is not trusted by the min).
    """
    prm = settings.params
    v_now = max(float(lead_v_mps[0]), 0.0)
    if lead_decel_mps2 > 0.0:
        from_now = float(lead_x_m[0]) + v_now**2 / (2.0 * lead_decel_mps2)
    else:
        from_now = float(lead_x_m[0]) if v_now < STANDING_MPS else math.inf
    from_end = (
        float(lead_x_m[-1])
        + max(float(lead_v_mps[-1]), 0.0) ** 2 / (2.0 * settings.ref_decel_mps2)
        - prm.beta * sigma_end_m
    )
    headway_room_m = 0.5 * LEAD_STOP_DECEL_MPS2 * prm.h_min_s**2
    return min(X_TL_M, from_now, from_end) - prm.d_min_m - headway_room_m


def capped_trajectory(
    times_s: np.ndarray, x_m: np.ndarray, v_mps: np.ndarray, cap_mps: float
) -> tuple[np.ndarray, np.ndarray]:
    """The predicted lead trajectory with its speed bounded (positions re-integrated): never
    above cap_mps, and never rising faster than LEAD_ACCEL_MPS2 from its measured speed.

    The PW model relaxes every cell to its equilibrium speed, v0 at any density below the
    critical one, within tau = 1 s. So a vehicle driving steadily below v0 in light traffic
    (a slow platoon, a truck) is predicted to speed up to v0 at once, and so is a lead that
    has just braked for a queue the warner cannot see, at 3 m/s^2 and more, which is what
    loosens the spacing constraint exactly when the lead closes in. Its own recent top speed
    and a comfortable acceleration bound where it will be."""
    v0 = max(float(v_mps[0]), 0.0)
    bound = np.minimum(cap_mps, v0 + LEAD_ACCEL_MPS2 * (times_s - times_s[0]))
    if bool(np.all(v_mps <= bound)):
        return x_m, v_mps
    v = np.minimum(v_mps, bound)
    steps = np.diff(times_s) * 0.5 * (v[:-1] + v[1:])
    return float(x_m[0]) + np.concatenate([[0.0], np.cumsum(steps)]), v


def spacing_relief_m(
    x0_m: float, v0_mps: float, lead_x0_m: float, t_s: np.ndarray, prm: MpcParams
) -> np.ndarray:
    """How much the minimum spacing is relaxed at times t_s from now: the ego's deficit now
    (how far it already is inside d_min + h_min v of the lead, 0 when it is not), fading
    linearly to 0 over SPACING_RECOVERY_S.

    Deviation from the paper's hard (slacked) constraint: a lead that brakes for something
    the warner cannot see puts the ego inside the minimum spacing before any warning can
    act (a warning period plus the latency). With the bound unchanged, the unavoidable
    violation in the first steps sets the slack, and the cheapest way to shrink it is full
    braking (u = 90 and more for a lead braking at 2.5 m/s^2). Starting the bound at the
    present deficit asks for no more than matching the lead and then winning the gap back
    within a few seconds; the ego never gets closer than it already is."""
    deficit_m = x0_m + prm.h_min_s * v0_mps - (lead_x0_m - prm.d_min_m)
    if deficit_m <= 0.0:
        return np.zeros_like(t_s)
    return deficit_m * np.clip(1.0 - t_s / SPACING_RECOVERY_S, 0.0, 1.0)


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
    lead_decel_mps2: float = 0.0,
    lead_speed_cap_mps: float = math.inf,
    plan_x_onset_m: float | None = None,
) -> PlanCase:
    """Turn the situation into ProblemData for an N-step horizon. `lead_decel_mps2` is the
    braking the lead was last seen doing (positive; 0 when unknown), `lead_speed_cap_mps` the
    top speed it was seen driving at (inf when unknown): see `capped_trajectory`.
    `plan_x_onset_m` is where a solved plan had the ego at the red onset when the prediction
    had it past the bar (`rlrws.mpc.warning`): the ego is no further on at the onset than
    that plan, so it has to stop if it can get to the bar before the red ends."""
    prm = settings.params
    t_steps = now_s + prm.dt_s * np.arange(1, n_steps + 1)

    red = red_interval(timing, now_s)
    onset_s = now_s if red is None else red[0]
    v_cap = settings.v_free_mps
    if prediction is not None:
        pred_t = prediction.times_s()
        ego_x_onset = position_at_s(pred_t, prediction.ego_x_m, prediction.ego_v_mps, onset_s)
    else:
        ego_x_onset = x0_m + max(v0_mps, 0.0) * (onset_s - now_s)
    if plan_x_onset_m is not None:
        ego_x_onset = min(ego_x_onset, plan_x_onset_m)

    inf = np.full(n_steps, np.inf)
    gap_min_ub, gap_max_lb = inf, -inf
    lead_present = lead_clears = False
    lead_stop_x_m = X_TL_M
    if prediction is not None and prediction.lead_x_m is not None:
        lead_present = True
        if prediction.lead_v_mps is None:
            raise ValueError("prediction has lead_x_m but no lead_v_mps")
        pred_lead_x, lead_v = capped_trajectory(
            pred_t, prediction.lead_x_m, prediction.lead_v_mps, lead_speed_cap_mps
        )
        sigma = prediction.lead_x_std_m
        if sigma is None:
            sigma = np.zeros_like(pred_lead_x)
        lead_x = resample(pred_t, pred_lead_x, t_steps, float(lead_v[-1]))
        margin = prm.beta * resample(pred_t, sigma, t_steps, 0.0)
        lead_x_onset = position_at_s(pred_t, pred_lead_x, lead_v, onset_s)
        lead_arrival_s = earliest_arrival_s(
            float(pred_lead_x[0]), float(lead_v[0]), prm.a_max_mps2, v_cap
        )
        lead_clears = not has_to_stop(red, now_s, lead_x_onset, lead_arrival_s)
        # the ego cannot be ahead of the minimum spacing behind its lead at the onset
        lead_v_onset = float(np.interp(onset_s, pred_t, lead_v))
        ego_x_onset = min(
            ego_x_onset, lead_x_onset - prm.d_min_m - prm.h_min_s * max(lead_v_onset, 0.0)
        )
        gap_min_ub = (
            lead_x
            - margin
            - prm.d_min_m
            + spacing_relief_m(
                x0_m, v0_mps, float(pred_lead_x[0]) - float(margin[0]), t_steps - now_s, prm
            )
        )
        if not lead_clears:
            lead_stop_x_m = _lead_stop_x_m(
                pred_lead_x, lead_v, sigma[-1], lead_decel_mps2, settings
            )
    # behind a lead that has to stop for this red the ego has to stop too, also when on its
    # own it could not reach the bar before the red ends (it would close up on the lead)
    ego_stops = (lead_present and not lead_clears) or has_to_stop(
        red, now_s, ego_x_onset, earliest_arrival_s(x0_m, v0_mps, prm.a_max_mps2, v_cap)
    )
    if lead_present:
        following = float(pred_lead_x[0]) - x0_m <= prm.d_max_m
        if following and not (lead_clears and ego_stops):
            gap_max_lb = lead_x + margin - prm.d_max_m
    stop_x_m = min(X_TL_M - settings.stop_margin_m, lead_stop_x_m)
    stop = (stop_x_m, settings.ref_decel_mps2, settings.ref_blend_mps) if ego_stops else None
    x_ref, v_ref = reference_trajectory(x0_m, v0_mps, n_steps, prm.dt_s, settings.v_free_mps, stop)
    if ego_stops:
        # the maximum spacing never asks a stopping ego to be further on than its stop
        # reference (see the module docstring): it would pull it after a lead predicted to
        # roll on through the bar, and over the bar itself
        gap_max_lb = np.minimum(gap_max_lb, x_ref)
    # the red-light constraint holds over this red whenever the ego is before the bar at its
    # onset, also when it is not expected to get there before the red ends: there it is
    # inactive, and it keeps a plan (a stopped ego's too) from ever crossing on red
    red_steps = np.zeros(n_steps, dtype=bool)
    if red is not None and ego_x_onset < X_TL_M:
        red_steps = (t_steps >= red[0]) & (t_steps < red[1])
    red_ub = np.where(red_steps, X_TL_M, np.inf)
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
        red=red,
        x_onset_m=ego_x_onset,
    )
