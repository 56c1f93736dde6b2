"""What every warner core shares: the latest observations and the checks before a decision.

The checks are the domain's safety rules, so they are written once and every warner that
builds on `GatedWarner` keeps them: a warning that does not apply is flagged by its status
and carries no advice. `warn` gives, checked in this order:

Flagged outputs carry no colour (`rlrws.common.display.NO_CUE`): a display shows nothing.

- INVALID_INPUT: no ego state yet, a non-finite time or state, or a negative speed;
- PASSED: the ego (moved to now at its speed) is at or past the stop bar;
- NO_SPAT: no timing, the current phase is unknown, or a go phase's end is unknown;
- a red of unknown end (J2735: minEndTime reached, no maxEndTime) is a red that lasts: the
  warner decides as for any red, status OK, and the reason says the end is unknown. Not
  NO_SPAT: the warning applies (the ego must stop), and a display or driver takes NO_SPAT
  as "no advice" (`hil.sim.drivers`), so a coloured NO_SPAT would be a stop cue nobody
  follows;
- otherwise the warner's own `_decide`. A decision that raises becomes a FALLBACK with the
  warner's `_error_value`: a bug or an odd input must not silence the warning.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Generic

from rlrws.common.display import NO_CUE, DisplayCue, warning_cue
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
from rlrws.core.protocol import Diagnostics, S


@dataclass(frozen=True, slots=True)
class Situation:
    """What the checks hand to a decision: an ego before the bar (moved to `now_s`) and the
    timing of a known phase; `status` and `reason` are what the checks found (OK; the reason
    says when the phase is a red of unknown end), which the decision keeps unless it fails."""

    now_s: float
    ego: VehicleState
    timing: SignalTiming
    status: WarningStatus
    reason: str


class GatedWarner(ABC, Generic[S]):
    """A warner core with the shared observations and checks; subclasses decide.

    `S` is the warner's own settings model (`WarnerPlugin.settings`); the checks read only
    what every warner's settings have (`rlrws.core.settings.WarnerSettings`: the algorithm,
    the colour bands). Not thread-safe; time only comes in through the arguments.
    """

    def __init__(self, settings: S) -> None:
        self.settings = settings
        self._timing: SignalTiming | None = None
        self._ego: VehicleState | None = None
        self._lead: VehicleState | None = None
        self._connected: tuple[VehicleState, ...] = ()

    @property
    @abstractmethod
    def diagnostics(self) -> Diagnostics:
        """Why the last `warn` decided what it did."""

    def prepare(self) -> None:  # noqa: B027 - a hook: a warner without one-off work
        """One-off work before the first warning (none unless a subclass has some)."""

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

    def predict(self, now_s: float) -> TrafficPrediction | None:
        """The 0.2 s timer; a warner without a traffic prediction has nothing to do."""
        return None

    # --- the decision ---------------------------------------------------------------------

    def warn(self, now_s: float) -> WarningOutput:
        """The 1 s timer: the current warning; never raises."""
        ego = self._ego
        if ego is None:
            return self._flagged(now_s, WarningStatus.INVALID_INPUT, "no ego state yet")
        if not math.isfinite(now_s) or not ego.is_finite() or ego.v_mps < 0.0:
            return self._flagged(now_s, WarningStatus.INVALID_INPUT, f"unusable ego {ego}")
        ego = _at(ego, now_s)
        if ego.x_m >= X_TL_M:
            self._passed()
            return self._flagged(now_s, WarningStatus.PASSED, "ego past the stop bar")
        timing = self._timing
        if timing is None:
            return self._flagged(now_s, WarningStatus.NO_SPAT, "no SPaT timing")
        current = current_event(timing, now_s)
        if current is None or current.phase is Phase.UNKNOWN:
            return self._flagged(now_s, WarningStatus.NO_SPAT, "no known current phase")
        status, reason = WarningStatus.OK, "ok"
        end_s = current.end_s()
        if end_s is None or not math.isfinite(end_s):
            if current.phase is not Phase.RED:
                return self._flagged(now_s, WarningStatus.NO_SPAT, "phase end unknown")
            reason = "red of unknown end (no maxEndTime), planned to last"
        try:
            return self._decide(Situation(now_s, ego, timing, status, reason))
        except Exception as exc:  # a bug or odd input must not silence the warning
            value, accel = self._error_value(ego, current.phase)
            self._flag(f"{type(exc).__name__}: {exc}")
            return self._output(
                now_s, value, accel, WarningStatus.FALLBACK, "fallback", "error", 0.0
            )

    @abstractmethod
    def _decide(self, situation: Situation) -> WarningOutput:
        """The warner's own decision where the checks let one be made."""

    @abstractmethod
    def _error_value(self, ego: VehicleState, phase: Phase) -> tuple[float, float]:
        """(value, advised acceleration) when `_decide` raised: the safe side for `phase`."""

    @abstractmethod
    def _flag(self, reason: str) -> None:
        """Record the reason of an output without a decision (flagged, or `_decide` raised)
        in the diagnostics."""

    def _passed(self) -> None:  # noqa: B027 - a hook: a warner without approach state
        """The ego is past the bar: forget what belonged to this approach (default: nothing)."""

    # --- outputs --------------------------------------------------------------------------

    def _flagged(self, now_s: float, status: WarningStatus, reason: str) -> WarningOutput:
        """No advice: value 0 and no circle at all (never a green), the status tells why."""
        self._flag(reason)
        return self._output(now_s, 0.0, 0.0, status, "none", "not_run", 0.0, cue=NO_CUE)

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
        cue: DisplayCue | None = None,
    ) -> WarningOutput:
        """A decision's output; `cue` replaces the display cue of the value (NO_CUE)."""
        cue = cue or warning_cue(value, self.settings.colors)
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


def current_event(timing: SignalTiming, now_s: float) -> PhaseEvent | None:
    """The event covering now_s: the first one not known to be over."""
    for event in timing.events:
        end_s = event.end_s()
        if end_s is None or now_s < end_s:
            return event
    return None
