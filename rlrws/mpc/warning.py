"""The MPC warning: situation in, warning value and plan out, never an exception.

`MpcWarner` picks the horizon stage from the distance to the bar, sets up the case, solves
with the QP path (linear driver model, solver 'auto' or 'qp') or IPOPT, warm-starting from the
previous plan shifted by the elapsed time. A failed solve, or any error inside it, gives a
result flagged `ok=False` whose value is never a green: the braking needed to stop before the
bar (or behind the lead) when the ego has to stop, at least `warning_from`; else no advice
(`advice` False, shown uncoloured). Without a plan nothing says that a pass is safe, and a
stop warning where the case logic needs no stop would be a false alarm; the previous plan's
value is not reused (it was a green with acceleration advice as often as not).

Besides the previous plan it remembers the lead's measured state from one warning to the next
(the start of each prediction): the braking the lead was seen doing and its top speed, which
the case logic uses where the PW prediction cannot know them (rlrws.mpc.cases).

While the ego has to stop for a red, the warning is a warning (`MpcSettings.stop_warning_floor`,
this project's addition to the paper): when the plan's first move, the value shown now, falls
below `warning_from` (the display's yellow) for an ego that has to stop (the case logic's
`ego_stops`) and is not at rest, the problem is solved again with that move bounded below by
`warning_from`, so the display never shows a green while a stop is needed. Without it the
MPC eases off to a green whenever the ego needs less braking than 0.5 m/s^2 to stop at the
bar: an ego slowed by something the warner cannot see (a queue at the bar, road-red-queue:
u 9.8 at 7.0 m/s, 50 m before the bar, then 5.9; v_ref never rises above the ego's speed, so
an ego slower than its stop profile is asked to hold that speed and brake later), or one
approaching slowly from far out. "At rest" is the speed that braking at `warning_from` takes
away in one warning period (0.5 m/s for a = -u/20 at u = 10): a faster ego can follow the
bounded move for a whole period without the plan going below standstill; a slower one is
coming to rest and is shown the plan's own value (which the gate raises to a `hold` while its
light is not green: an ego at rest on red is never shown a green). A plan whose first move is
a warning already is solved once, as before.

A pass is checked against the plan that makes it (`MpcSettings.replan_late_pass`, this
project's addition to the paper): the case logic has the ego clear the bar before the red
onset when the prediction puts it past the bar by then, but the Payne-Whitham prediction
relaxes an ego below the free-flow speed to that speed within a second, faster than any plan
may accelerate (u_min = -20 is +1 m/s^2). Then no red-light constraint holds, v_ref is the
free-flow speed and the plan advises +1 m/s^2 into the red (a field stream: 87 m out at
13 m/s, the green ending in 4 s: green, u = -20, the plan at the bar 1.6 s into the red).
When the solved pass is still before the bar at the red onset, the case is set up again with
the ego where that plan has it then (`plan_case`'s `plan_x_onset_m`): it has to stop if it
can get to the bar before the red ends, and the red-light constraint holds; the solve times
add up and the reason says so. The gate's rule (`rlrws.core.gate`: no decision green, or
advising acceleration, whose plan enters on red) is the last line for every formulation; this
re-plan is what makes the MPC advise the stop rather than the gate's bare yellow.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from rlrws.common.params import ColorBands
from rlrws.common.types import X_TL_M, SignalTiming, TrafficPrediction, VehicleState
from rlrws.mpc.cases import PlanCase, plan_case, position_at_s
from rlrws.mpc.driver_models import driver_model, warning_for_accel
from rlrws.mpc.problem import MpcProblem, RawSolution
from rlrws.mpc.schedule import horizon_stage, horizon_steps, stages
from rlrws.mpc.settings import MpcSettings

FALLBACK_SOLVER = "fallback"
MIN_STOP_ROOM_M = 0.5
LEAD_SAME_TOL_M = 5.0
"""A lead seen this far from where the last one would be now is another vehicle."""
LEAD_MAX_GAP_S = 2.5
"""Lead speeds further apart than this give no braking estimate."""
LEAD_CAP_MIN_MPS = 5.0
"""A lead seen no faster than this (leaving a queue) tells nothing about its desired speed."""


@dataclass(frozen=True, slots=True)
class MpcResult:
    """One warning decision. `ok` is False for a fallback; `reason` says why (a fallback, or
    a pass re-planned as a stop); `advice` is False for a fallback without a value to show
    (no stop needed, no plan: shown uncoloured, never a green).

    `slacks` are the solved gamma_v, gamma_x, red, min-gap and max-gap slacks (the order of
    rlrws.mpc.problem.SLACK_*): a red slack above 0 means the ego can no longer keep
    x <= x_tl - v tau_tl, i.e. it cannot stop in time any more."""

    ok: bool
    value: float
    advised_accel_mps2: float
    solver: str
    solver_status: str
    solve_ms: float
    case: PlanCase
    plan_t_s: tuple[float, ...] = ()
    plan_u: tuple[float, ...] = ()
    plan_x_m: tuple[float, ...] = ()
    plan_v_mps: tuple[float, ...] = ()
    slacks: tuple[float, ...] = ()
    reason: str = ""
    advice: bool = True


@dataclass(frozen=True, slots=True)
class _LeadSeen:
    t_s: float
    x_m: float
    v_mps: float
    top_mps: float  # the highest speed this lead was seen at


@dataclass(frozen=True, slots=True)
class _Previous:
    t_s: float
    n_steps: int
    decision: np.ndarray
    result: MpcResult


class MpcWarner:
    """Caches one MpcProblem per horizon length (50, 40, 30 steps) and the last plan.

    `warning_from` is the lowest value the display shows as a warning (the yellow band's
    start): what the value shown to an ego that has to stop does not fall below (see the
    module docstring)."""

    def __init__(
        self, settings: MpcSettings | None = None, warning_from: float | None = None
    ) -> None:
        self.settings = settings or MpcSettings()
        self.warning_from = ColorBands().yellow_from if warning_from is None else warning_from
        self.driver = driver_model(self.settings.driver_model)
        if self.settings.solver == "qp" and not self.driver.is_linear:
            raise ValueError(
                f"solver 'qp' needs a linear driver model; {self.driver.name!r} is not"
            )
        use_qp = self.settings.solver == "qp" or (
            self.settings.solver == "auto" and self.driver.is_linear
        )
        self.path = self.settings.qp_backend if use_qp else "ipopt"
        self._problems: dict[int, MpcProblem] = {}
        self._previous: _Previous | None = None
        self._lead_seen: _LeadSeen | None = None

    def problem(self, n_steps: int) -> MpcProblem:
        if n_steps not in self._problems:
            self._problems[n_steps] = MpcProblem(n_steps, self.driver, self.settings)
        return self._problems[n_steps]

    def prepare(self) -> None:
        """Build the solver of every horizon stage now (at startup) rather than in the first
        warning of each stage, which would then take tens to hundreds of milliseconds."""
        prm = self.settings.params
        for stage in stages(prm.horizon_s):
            self.problem(horizon_steps(stage.horizon_s, prm.dt_s)).solver(self.path)

    def reset(self) -> None:
        """Forget the previous plan (the ego passed the bar: a new approach comes next)."""
        self._previous = None
        self._lead_seen = None

    def rest_mps(self, ego: VehicleState) -> float:
        """At or below this speed the ego is at rest for the warning floor: the speed that
        braking at `warning_from` takes away in one warning period."""
        prm = self.settings.params
        period_s = max(1, round(prm.update_period_s / prm.dt_s)) * prm.dt_s
        return -float(self.driver.accel(self.warning_from, ego.x_m, ego.v_mps)) * period_s

    def _floors_warning(self, case: PlanCase, ego: VehicleState) -> bool:
        """The value shown now must be a warning: the ego has to stop and is not at rest."""
        return (
            self.settings.stop_warning_floor and case.ego_stops and ego.v_mps > self.rest_mps(ego)
        )

    def _observe_lead(
        self, now_s: float, prediction: TrafficPrediction | None
    ) -> tuple[float, float]:
        """(braking, speed cap) of the lead from its measured states at the start of the
        predictions: its braking over the last warning period (0 for a new lead), and the top
        speed it was seen at, when that says something about its desired speed (at least
        LEAD_CAP_MIN_MPS; else inf). The prediction carries no acceleration, and the PW model
        lets a lead braking for a queue it cannot see roll on to the bar and a lead cruising
        below v0 speed up to v0 (see rlrws.mpc.cases.capped_trajectory)."""
        if prediction is None or prediction.lead_x_m is None or prediction.lead_v_mps is None:
            self._lead_seen = None
            return 0.0, math.inf
        x_m, v_mps = float(prediction.lead_x_m[0]), float(prediction.lead_v_mps[0])
        last = self._lead_seen
        decel = 0.0
        same = last is not None and 0.0 < now_s - last.t_s <= LEAD_MAX_GAP_S
        if last is not None and same:
            dt = now_s - last.t_s
            expected_x = last.x_m + 0.5 * (last.v_mps + v_mps) * dt
            same = abs(x_m - expected_x) <= LEAD_SAME_TOL_M
            if same:
                decel = max((last.v_mps - v_mps) / dt, 0.0)
        top = max(v_mps, last.top_mps) if last is not None and same else v_mps
        self._lead_seen = _LeadSeen(now_s, x_m, v_mps, top)
        return decel, top if top >= LEAD_CAP_MIN_MPS else math.inf

    def solve(
        self,
        now_s: float,
        ego: VehicleState,
        prediction: TrafficPrediction | None,
        timing: SignalTiming,
        path: str | None = None,
    ) -> MpcResult:
        """Warning for an ego before the bar with finite state (the caller checks those)."""
        prm = self.settings.params
        path = path or self.path
        stage = horizon_stage(X_TL_M - ego.x_m, prm.horizon_s)
        n_steps = horizon_steps(stage.horizon_s, prm.dt_s)
        a0 = ego.a_mps2 if math.isfinite(ego.a_mps2) else 0.0
        lead_decel, lead_cap = self._observe_lead(now_s, prediction)

        def case_for(plan_x_onset_m: float | None = None) -> PlanCase:
            return plan_case(
                now_s,
                ego.x_m,
                ego.v_mps,
                a0,
                prediction,
                timing,
                stage,
                n_steps,
                self.settings,
                lead_decel_mps2=lead_decel,
                lead_speed_cap_mps=lead_cap if self.settings.lead_speed_cap else math.inf,
                plan_x_onset_m=plan_x_onset_m,
            )

        case = case_for()
        result, decision = self._solved(now_s, ego, case, path)
        short_m = self._late_pass(case, result)
        if short_m is not None:
            first_ms = result.solve_ms
            case = case_for(short_m)
            result, decision = self._solved(now_s, ego, case, path)
            why = (
                f"pass re-planned as a stop: the plan was {X_TL_M - short_m:.1f} m before "
                f"the bar at the red onset in {case.red[0] - now_s:.1f} s"  # type: ignore[index]
            )
            reason = f"{why}; {result.reason}" if result.reason else why
            result = dataclasses.replace(result, solve_ms=first_ms + result.solve_ms, reason=reason)
        if decision is not None:
            self._previous = _Previous(now_s, n_steps, decision, result)
        return result

    def _solved(
        self, now_s: float, ego: VehicleState, case: PlanCase, path: str
    ) -> tuple[MpcResult, np.ndarray | None]:
        """One case solved (again with the first move floored where the ego has to stop), or
        its fallback; with the solver's decision vector (None for a fallback)."""
        floor = self._floors_warning(case, ego)
        try:
            problem = self.problem(case.n_steps)
            warm = self._warm_start(now_s, case.n_steps)
            raw = problem.solve(path, case.data, warm)
            if floor and raw.success and float(raw.u[0]) < self.warning_from:
                first_ms = raw.solve_ms
                raw = problem.solve(path, case.data, raw.decision, self.warning_from)
                raw = dataclasses.replace(raw, solve_ms=first_ms + raw.solve_ms)
        except Exception as exc:  # a solver error must not take the warner down
            return self._fallback(ego, case, f"{type(exc).__name__}: {exc}", path), None
        if not raw.success:
            return self._fallback(ego, case, f"solver: {raw.status}", path, raw.solve_ms), None
        return self._result(now_s, ego, case, raw, path), raw.decision

    def _late_pass(self, case: PlanCase, result: MpcResult) -> float | None:
        """Where the solved plan has the ego at the red onset when the case logic had it
        clear the bar before then (the prediction got it there, the plan does not: see the
        module docstring), None otherwise or with `replan_late_pass` off."""
        if not (self.settings.replan_late_pass and result.ok and case.red is not None):
            return None
        if case.x_onset_m < X_TL_M:
            return None
        x_m = position_at_s(
            np.asarray(result.plan_t_s),
            np.asarray(result.plan_x_m),
            np.asarray(result.plan_v_mps),
            case.red[0],
        )
        return x_m if x_m < X_TL_M else None

    def _result(
        self, now_s: float, ego: VehicleState, case: PlanCase, raw: RawSolution, path: str
    ) -> MpcResult:
        dt = self.settings.params.dt_s
        u0 = float(raw.u[0])
        return MpcResult(
            ok=True,
            value=u0,
            advised_accel_mps2=float(self.driver.accel(u0, ego.x_m, ego.v_mps)),
            solver=path,
            solver_status=raw.status,
            solve_ms=raw.solve_ms,
            case=case,
            plan_t_s=tuple((now_s + dt * np.arange(case.n_steps + 1)).tolist()),
            plan_u=tuple(raw.u.tolist()),
            plan_x_m=tuple(raw.x_m.tolist()),
            plan_v_mps=tuple(raw.v_mps.tolist()),
            slacks=tuple(raw.slacks.tolist()),
        )

    def _warm_start(self, now_s: float, n_steps: int) -> np.ndarray:
        """The previous decision shifted by the elapsed warning periods, last move repeated."""
        problem = self.problem(n_steps)
        prev = self._previous
        if prev is None or prev.n_steps != n_steps or now_s < prev.t_s:
            return np.zeros(problem.n_decision)
        period_s = problem.hold_steps * self.settings.params.dt_s
        shift = min(round((now_s - prev.t_s) / period_s), problem.n_moves - 1)
        moves = prev.decision[: problem.n_moves]
        shifted = np.concatenate([moves[shift:], np.full(shift, moves[-1])])
        return np.concatenate([shifted, prev.decision[problem.n_moves :]])

    def _fallback(
        self,
        ego: VehicleState,
        case: PlanCase,
        reason: str,
        path: str,
        solve_ms: float = 0.0,
    ) -> MpcResult:
        """The result of a failed solve, never a green: where the ego has to stop, the braking
        that stops it before the bar (or behind the lead), at least a warning (there is no
        plan whose own value could say the ego is coming to rest); where it does not, no
        advice (`advice` False: shown uncoloured), since without a plan nothing tells that
        a pass is safe, and a stop warning would be a false alarm."""
        status = f"{path}: {reason}"
        if case.ego_stops:
            value = max(self.stop_value(ego, case.stop_x_m), self.warning_from)
            accel = float(self.driver.accel(value, ego.x_m, ego.v_mps))
            reason = f"{reason}; fallback: the stop value, at least a warning"
        else:
            value, accel = 0.0, 0.0
            reason = f"{reason}; fallback: no stop needed and no plan to trust, not coloured"
        return MpcResult(
            ok=False,
            value=value,
            advised_accel_mps2=accel,
            solver=FALLBACK_SOLVER,
            solver_status=status,
            solve_ms=solve_ms,
            case=case,
            reason=reason,
            advice=case.ego_stops,
        )

    def stop_value(self, ego: VehicleState, stop_x_m: float | None = None) -> float:
        """The warning whose braking (through the driver model) stops the ego at stop_x_m
        (default: the stop margin before the bar): the safe value without a plan to trust."""
        prm = self.settings.params
        if stop_x_m is None:
            stop_x_m = X_TL_M - self.settings.stop_margin_m
        room_m = max(stop_x_m - ego.x_m, MIN_STOP_ROOM_M)
        accel = -(ego.v_mps**2) / (2.0 * room_m)
        return warning_for_accel(self.driver, accel, ego.x_m, ego.v_mps, prm.u_min, prm.u_max)
