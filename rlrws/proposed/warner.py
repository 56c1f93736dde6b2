"""The proposed warner (registered as `rlrws`): traffic prediction and the MPC warning.

It composes the paper's two stages on the shared observations and checks of
`rlrws.core.gate`, configured by its own settings (`rlrws.proposed.settings`): `predict`
(the 0.2 s timer) runs the UKF update and the 10 s Payne-Whitham prediction
(`rlrws.prediction`), `warn` (the 1 s timer) the MPC (`rlrws.mpc`) against that prediction
and the SPaT timing. A failed solve gives a FALLBACK with a safe value, or none (uncoloured;
see `rlrws.mpc.warning`); a prediction older than `prediction_max_age_s` or not finite is not
used (the MPC then assumes constant speed).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from rlrws.common.display import NO_CUE
from rlrws.common.types import (
    X_TL_M,
    FilterEstimate,
    Phase,
    TrafficPrediction,
    VehicleState,
    WarningOutput,
    WarningStatus,
)
from rlrws.core.gate import GatedWarner, Situation
from rlrws.mpc import MpcResult, MpcWarner
from rlrws.prediction.predictor import TrafficPredictor
from rlrws.proposed.settings import ProposedSettings


@dataclass(frozen=True, slots=True)
class ProposedDiagnostics:
    """What the last `warn` decided from, beyond WarningOutput (for logs and figures).

    `prediction`: the traffic prediction the decision planned against (None: none usable);
    `estimate`: what the filter believed when that prediction was made (its state, covariance
    and last innovation), None without a prediction. The shell publishes the two beside the
    warning (`rlrws.messages.prediction`)."""

    reason: str
    prediction: TrafficPrediction | None
    mpc: MpcResult | None
    estimate: FilterEstimate | None = None


class ProposedWarner(GatedWarner[ProposedSettings]):
    """One ego's proposed warner. Not thread-safe; time only comes in through the arguments."""

    def __init__(
        self, settings: ProposedSettings | None = None, predictor: TrafficPredictor | None = None
    ) -> None:
        """`predictor` replaces the one built from the settings (the benchmark times it)."""
        super().__init__(settings or ProposedSettings())
        self._mpc = MpcWarner(self.settings.mpc, self.settings.colors.yellow_from)
        self._predictor = predictor or TrafficPredictor(
            self.settings.traffic, self.settings.predictor
        )
        self._prediction: TrafficPrediction | None = None
        self._diagnostics = ProposedDiagnostics("no warning yet", None, None)
        # why the last `predict` gave no prediction, when the predictor raised
        self.prediction_error: str | None = None

    @property
    def diagnostics(self) -> ProposedDiagnostics:
        return self._diagnostics

    def prepare(self) -> None:
        """Build the MPC solvers now, so that no warning pays for them (tens to hundreds of
        milliseconds a horizon stage)."""
        self._mpc.prepare()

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

    def _decide(self, situation: Situation) -> WarningOutput:
        now_s, status, reason = situation.now_s, situation.status, situation.reason
        prediction = self._prediction
        if prediction is not None and not (
            0.0 <= now_s - prediction.t0_s <= self.settings.prediction_max_age_s
            and _finite_prediction(prediction)
        ):
            prediction = None
        result = self._mpc.solve(now_s, situation.ego, prediction, situation.timing)
        if not result.ok:
            status, reason = WarningStatus.FALLBACK, result.reason
        elif result.reason:
            reason = f"{reason}; {result.reason}"
        self._diagnostics = ProposedDiagnostics(
            reason, prediction, result, self._estimate(prediction)
        )
        return self._output(
            now_s,
            result.value,
            result.advised_accel_mps2,
            status,
            result.solver,
            result.solver_status,
            result.solve_ms,
            plan=(result.plan_t_s, result.plan_u, result.plan_x_m, result.plan_v_mps),
            cue=None if result.advice else NO_CUE,
        )

    def _error_value(self, ego: VehicleState, phase: Phase) -> tuple[float, float] | None:
        """Under a yellow or red the braking to stop before the bar (or d_min behind an
        observed lead), at least a warning; under a green none (None: shown uncoloured), since
        a failed decision cannot tell a pass from a stop there, and a stop warning under a
        green would be a false alarm."""
        if phase is Phase.GREEN:
            return None
        mpc = self.settings.mpc
        stop_x_m = X_TL_M - mpc.stop_margin_m
        lead = self._lead
        if lead is not None and lead.is_finite():
            stop_x_m = min(stop_x_m, lead.x_m - mpc.params.d_min_m)
        value = max(self._mpc.stop_value(ego, stop_x_m), self.settings.colors.yellow_from)
        return value, float(self._mpc.driver.accel(value, ego.x_m, ego.v_mps))

    def _raised(self, ego: VehicleState, value: float, accel_mps2: float) -> tuple[float, float]:
        """At least the yellow band's start, advising what the driver model makes of it."""
        value = max(value, self.settings.colors.yellow_from)
        return value, min(float(self._mpc.driver.accel(value, ego.x_m, ego.v_mps)), 0.0)

    def _at_rest(self, ego: VehicleState) -> bool:
        """At rest as the MPC's warning floor has it (`MpcWarner.rest_mps`)."""
        return ego.v_mps <= self._mpc.rest_mps(ego)

    def _amend(self, reason: str) -> None:
        self._diagnostics = dataclasses.replace(self._diagnostics, reason=reason)

    def _flag(self, reason: str) -> None:
        prediction = self._prediction
        self._diagnostics = ProposedDiagnostics(
            reason, prediction, None, self._estimate(prediction)
        )

    def _estimate(self, prediction: TrafficPrediction | None) -> FilterEstimate | None:
        """The filter's belief behind `prediction` (the last `predict` made both), or None."""
        return None if prediction is None else self._predictor.estimate()

    def _passed(self) -> None:
        self._mpc.reset()  # the next approach starts without this one's plan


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
