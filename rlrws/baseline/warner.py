"""The baseline as a warner core (registered as `baseline`): Gelbal's rule behind the shared
checks of `rlrws.core.gate`, configured by its own settings (`rlrws.baseline.settings`). It
has no traffic prediction; its warning is a step. The gate's rule "never advise going into a
red" judges its green by the ego at constant speed (it has no plan), and raises a decision to
the step's full warning."""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass

from rlrws.baseline.rule import WARNING_VALUE, BaselineDecision, baseline_decision
from rlrws.baseline.settings import NAME, BaselineWarnerSettings
from rlrws.common.display import NO_CUE
from rlrws.common.types import Phase, VehicleState, WarningOutput, WarningStatus
from rlrws.core.gate import GatedWarner, Situation
from rlrws.core.protocol import WarnerPlugin

SOLVER = "baseline"


@dataclass(frozen=True, slots=True)
class BaselineDiagnostics:
    """Why the last `warn` decided what it did, and Gelbal's quantities when it decided."""

    reason: str
    decision: BaselineDecision | None


class BaselineWarner(GatedWarner[BaselineWarnerSettings]):
    """One ego's baseline warner."""

    def __init__(self, settings: BaselineWarnerSettings | None = None) -> None:
        super().__init__(settings or BaselineWarnerSettings())
        self._diagnostics = BaselineDiagnostics("no warning yet", None)

    @property
    def diagnostics(self) -> BaselineDiagnostics:
        return self._diagnostics

    def _decide(self, situation: Situation) -> WarningOutput:
        now_s, status, reason = situation.now_s, situation.status, situation.reason
        t0 = time.perf_counter()
        decision = baseline_decision(now_s, situation.ego, situation.timing, self.settings.baseline)
        solve_ms = 1e3 * (time.perf_counter() - t0)
        unknown = decision.t_rem_s is None  # no advice possible: nothing is shown
        if unknown:
            status, reason = WarningStatus.NO_SPAT, "remaining green/yellow time unknown"
        self._diagnostics = BaselineDiagnostics(reason, decision)
        return self._output(
            now_s,
            decision.value,
            decision.advised_accel_mps2,
            status,
            SOLVER,
            "warn" if decision.warn else "no_warn",
            solve_ms,
            cue=NO_CUE if unknown else None,
        )

    def _error_value(self, ego: VehicleState, phase: Phase) -> tuple[float, float] | None:
        """The full warning and its deceleration, unless green: there the failed rule cannot
        tell a pass from a stop, so no advice (None: shown uncoloured, never a green)."""
        if phase is Phase.GREEN:
            return None
        return WARNING_VALUE, -self.settings.baseline.decel_mps2

    def _raised(self, ego: VehicleState, value: float, accel_mps2: float) -> tuple[float, float]:
        """The step's safe side is the warning itself (the baseline has no graded value)."""
        return WARNING_VALUE, -self.settings.baseline.decel_mps2

    def _at_rest(self, ego: VehicleState) -> bool:
        """At rest as Gelbal's rule has it here (`BaselineSettings.stopped_below_mps`)."""
        return ego.v_mps < self.settings.baseline.stopped_below_mps

    def _amend(self, reason: str) -> None:
        self._diagnostics = dataclasses.replace(self._diagnostics, reason=reason)

    def _flag(self, reason: str) -> None:
        self._diagnostics = BaselineDiagnostics(reason, None)


BASELINE = WarnerPlugin(
    name=NAME,
    graded=False,
    summary="Gelbal et al. 2020: warn (100) when t_veh = d / v exceeds the green left",
    build=BaselineWarner,
    settings=BaselineWarnerSettings,
)
