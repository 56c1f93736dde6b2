"""The warner core: timestamped observations and time in, one warning out. No I/O.

The shell feeds the latest observations (SPaT timing of the ego's signal group, ego, lead,
connected vehicles), calls `predict` on its 0.2 s timer (UKF update + 10 s traffic
prediction) and `warn` on its 1 s timer. `warn` never raises: every input it cannot use
gives a flagged output (status), and a failed solve gives a FALLBACK with a safe value.

Statuses `warn` gives, checked in this order:
- INVALID_INPUT: no ego state yet, a non-finite time or state, or a negative speed;
- PASSED: the ego (moved to now at its speed) is at or past the stop bar;
- NO_SPAT: no timing, or the current phase or its end time is unknown. The value is 0
  (green) except under a red of unknown end, where it is still the stop advice (the red is
  planned to last): a flag, never a silent green;
- FALLBACK: the MPC failed (see `rlrws.mpc.warning`); OK otherwise.
The baseline gives NO_SPAT when its remaining green/yellow time is unknown.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from rlrws.baseline import BaselineDecision, baseline_decision
from rlrws.common.display import warning_cue
from rlrws.common.types import (
    X_TL_M,
    Phase,
    PhaseEvent,
    SignalTiming,
    TrafficPrediction,
    VehicleState,
    WarningOutput,
    WarningStatus,
)
from rlrws.core.settings import WarnerSettings
from rlrws.mpc import MpcResult, MpcWarner
from rlrws.prediction.predictor import TrafficPredictor

BASELINE_SOLVER = "baseline"


@dataclass(frozen=True, slots=True)
class WarnerDiagnostics:
    """What the last `warn` decided from, beyond WarningOutput (for logs and figures)."""

    reason: str
    prediction: TrafficPrediction | None
    mpc: MpcResult | None
    baseline: BaselineDecision | None


class Warner:
    """One ego's warner. Not thread-safe; time only comes in through the arguments."""

    def __init__(
        self, settings: WarnerSettings | None = None, predictor: TrafficPredictor | None = None
    ) -> None:
        """`predictor` replaces the one built from the settings (the benchmark times it)."""
        self.settings = settings or WarnerSettings()
        self._mpc = MpcWarner(self.settings.mpc)
        self._predictor = predictor or TrafficPredictor(
            self.settings.traffic, self.settings.predictor
        )
        self._timing: SignalTiming | None = None
        self._ego: VehicleState | None = None
        self._lead: VehicleState | None = None
        self._connected: tuple[VehicleState, ...] = ()
        self._prediction: TrafficPrediction | None = None
        self.diagnostics = WarnerDiagnostics("no warning yet", None, None, None)
        # why the last `predict` gave no prediction, when the predictor raised
        self.prediction_error: str | None = None

    def prepare(self) -> None:
        """Build the MPC solvers now; call once at startup so no warning pays for it."""
        self._mpc.prepare()

    # --- observations ---------------------------------------------------------------------

    def observe_signal(self, timing: SignalTiming | None) -> None:
        self._timing = timing

    def observe_ego(self, ego: VehicleState) -> None:
        self._ego = ego

    def observe_lead(self, lead: VehicleState | None) -> None:
        self._lead = lead

    def observe_connected(self, vehicles: Sequence[VehicleState]) -> None:
        """The connected vehicles on the ego's lane now (replaces the previous set)."""
        self._connected = tuple(vehicles)

    # --- timers ---------------------------------------------------------------------------

    def predict(self, now_s: float) -> TrafficPrediction | None:
        """The 0.2 s timer: UKF update and 10 s prediction; None without a usable ego or when
        the predictor fails (`prediction_error` says why; the MPC then assumes constant
        speed). Never raises."""
        ego = self._ego
        if ego is None or not ego.is_finite() or not math.isfinite(now_s):
            self._prediction = None
            return None
        lead = self._lead if self._lead is not None and self._lead.is_finite() else None
        connected = [
            v
            for v in self._connected
            if v.is_finite() and now_s - v.stamp_s <= self.settings.connected_max_age_s
        ]
        try:
            self._predictor.update(now_s, ego, lead, connected, self._timing)
            self._prediction = self._predictor.predict(now_s, ego, lead, self._timing)
            self.prediction_error = None
        except Exception as exc:  # a filter failure must not stop the timer; MPC goes on
            self._prediction = None
            self.prediction_error = f"{type(exc).__name__}: {exc}"
        return self._prediction

    def warn(self, now_s: float) -> WarningOutput:
        """The 1 s timer: the current warning; never raises."""
        algorithm = self.settings.algorithm
        ego = self._ego
        if ego is None:
            return self._flagged(now_s, WarningStatus.INVALID_INPUT, "no ego state yet")
        if not math.isfinite(now_s) or not ego.is_finite() or ego.v_mps < 0.0:
            return self._flagged(now_s, WarningStatus.INVALID_INPUT, f"unusable ego {ego}")
        ego = _at(ego, now_s)
        if ego.x_m >= X_TL_M:
            self._mpc.reset()  # the next approach starts without this one's plan
            return self._flagged(now_s, WarningStatus.PASSED, "ego past the stop bar")
        timing = self._timing
        if timing is None:
            return self._flagged(now_s, WarningStatus.NO_SPAT, "no SPaT timing")
        current = _current_event(timing, now_s)
        if current is None or current.phase is Phase.UNKNOWN:
            return self._flagged(now_s, WarningStatus.NO_SPAT, "no known current phase")
        status, reason = WarningStatus.OK, "ok"
        end_s = current.end_s()
        if end_s is None or not math.isfinite(end_s):
            if current.phase is not Phase.RED:
                return self._flagged(now_s, WarningStatus.NO_SPAT, "phase end unknown")
            status, reason = WarningStatus.NO_SPAT, "red of unknown end, planned to last"
        try:
            if algorithm == "baseline":
                return self._baseline(now_s, ego, timing, status, reason)
            return self._rlrws(now_s, ego, timing, status, reason)
        except Exception as exc:  # a bug or odd input must not silence the warning
            value = self._error_fallback_value(ego, current.phase)
            self.diagnostics = WarnerDiagnostics(
                f"{type(exc).__name__}: {exc}", self._prediction, None, None
            )
            accel = float(self._mpc.driver.accel(value, ego.x_m, ego.v_mps))
            return self._output(
                now_s, value, accel, WarningStatus.FALLBACK, "fallback", "error", 0.0
            )

    # --- algorithms -----------------------------------------------------------------------

    def _rlrws(
        self,
        now_s: float,
        ego: VehicleState,
        timing: SignalTiming,
        status: WarningStatus,
        reason: str,
    ) -> WarningOutput:
        prediction = self._prediction
        if prediction is not None and not (
            0.0 <= now_s - prediction.t0_s <= self.settings.prediction_max_age_s
            and _finite_prediction(prediction)
        ):
            prediction = None
        result = self._mpc.solve(now_s, ego, prediction, timing)
        if not result.ok:
            status, reason = WarningStatus.FALLBACK, result.reason
        self.diagnostics = WarnerDiagnostics(reason, prediction, result, None)
        return self._output(
            now_s,
            result.value,
            result.advised_accel_mps2,
            status,
            result.solver,
            result.solver_status,
            result.solve_ms,
            plan=(result.plan_t_s, result.plan_u, result.plan_x_m, result.plan_v_mps),
        )

    def _baseline(
        self,
        now_s: float,
        ego: VehicleState,
        timing: SignalTiming,
        status: WarningStatus,
        reason: str,
    ) -> WarningOutput:
        t0 = time.perf_counter()
        decision = baseline_decision(now_s, ego, timing, self.settings.baseline)
        solve_ms = 1e3 * (time.perf_counter() - t0)
        if decision.t_rem_s is None:
            status, reason = WarningStatus.NO_SPAT, "remaining green/yellow time unknown"
        self.diagnostics = WarnerDiagnostics(reason, self._prediction, None, decision)
        return self._output(
            now_s,
            decision.value,
            decision.advised_accel_mps2,
            status,
            BASELINE_SOLVER,
            "warn" if decision.warn else "no_warn",
            solve_ms,
        )

    def _error_fallback_value(self, ego: VehicleState, phase: Phase) -> float:
        """Braking to stop before the bar (or d_min behind an observed lead) unless green."""
        stop_x_m = X_TL_M - self.settings.mpc.stop_margin_m
        lead = self._lead
        if lead is not None and lead.is_finite():
            stop_x_m = min(stop_x_m, lead.x_m - self.settings.mpc.params.d_min_m)
        if phase is Phase.GREEN and stop_x_m == X_TL_M - self.settings.mpc.stop_margin_m:
            return 0.0
        return self._mpc.stop_value(ego, stop_x_m)

    # --- outputs --------------------------------------------------------------------------

    def _flagged(self, now_s: float, status: WarningStatus, reason: str) -> WarningOutput:
        """No advice: value 0 with its display cue, the status tells why."""
        self.diagnostics = WarnerDiagnostics(reason, self._prediction, None, None)
        return self._output(now_s, 0.0, 0.0, status, "none", "not_run", 0.0)

    def _output(
        self,
        now_s: float,
        value: float,
        advised_accel_mps2: float,
        status: WarningStatus,
        solver: str,
        solver_status: str,
        solve_ms: float,
        plan: tuple[tuple[float, ...], ...] = ((), (), (), ()),
    ) -> WarningOutput:
        cue = warning_cue(value, self.settings.colors)
        return WarningOutput(
            t_s=now_s,
            value=value,
            color=cue.color,
            diameter=cue.diameter,
            advised_accel_mps2=advised_accel_mps2,
            status=status,
            algorithm=self.settings.algorithm,
            solver=solver,
            solver_status=solver_status,
            solve_ms=solve_ms,
            spat_stamp_s=self._timing.stamp_s if self._timing is not None else None,
            plan_t_s=plan[0],
            plan_u=plan[1],
            plan_x_m=plan[2],
            plan_v_mps=plan[3],
        )


def _at(ego: VehicleState, now_s: float) -> VehicleState:
    """The ego moved to now at its measured speed (observations arrive up to a period old)."""
    age_s = now_s - ego.stamp_s
    if age_s <= 0.0:
        return ego
    return VehicleState(now_s, ego.x_m + ego.v_mps * age_s, ego.v_mps, ego.a_mps2)


def _finite_prediction(prediction: TrafficPrediction) -> bool:
    """The trajectories the MPC reads are all finite (else it plans without the prediction)."""
    arrays = (
        prediction.ego_x_m,
        prediction.ego_v_mps,
        prediction.lead_x_m,
        prediction.lead_v_mps,
        prediction.lead_x_std_m,
    )
    return all(a is None or bool(np.all(np.isfinite(a))) for a in arrays)


def _current_event(timing: SignalTiming, now_s: float) -> PhaseEvent | None:
    """The event covering now_s: the first one not known to be over."""
    for event in timing.events:
        end_s = event.end_s()
        if end_s is None or now_s < end_s:
            return event
    return None
