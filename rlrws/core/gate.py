"""What every warner core shares: the latest observations and the checks around a decision.

The checks are the domain's safety rules, so they are written once and every warner that
builds on `GatedWarner` keeps them: a warning that does not apply is flagged by its status
and carries no advice, and no decision shows a green (or advises acceleration) that the
situation forbids. `warn` gives, checked in this order:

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
  warner's `_error_value` (None: no safe value, shown uncoloured): a bug or an odd input
  must not silence the warning.

Every coloured decision then passes one rule, "never advise going into a red": a decision
that is green (a value below the yellow band, `colors.yellow_from`) or advises acceleration
is raised to the safe side (`_raised`: at least `yellow_from`, no acceleration) when
- the timing says no green may be shown (`SignalTiming.no_green`, e.g. preemption active:
  the controller may cut any phase short), reason `no_green: ...`;
- the ego is at rest (`_at_rest`) before the bar while its light is not green: reason
  `hold`, advised acceleration 0 (the ego is to stay where it is; a green circle at a red
  light is what a driver at rest takes for "go");
- the decision's own trajectory (its plan, else the ego at its advised acceleration) reaches
  the bar when the light is certainly red (`rlrws.core.red_entry`: after the latest end of
  the permissive phase before it, before the red can have ended), reason `would enter on
  red ...`.
A FALLBACK still green after that is shown uncoloured: a fallback has no plan to trust for a
pass, so it is either the safe side (the warner's stop value, at least a warning) or no
advice at all, never a green. These rules are the domain's, not a warner's tuning: they hold
for every warner and every formulation (the paper's too). `SignalTiming.caveat` (what the
shell made conservative about the timing) is the shell's to say: it ends the warning's
reason whatever the core (`rlrws.app.shell`).
"""

from __future__ import annotations

import dataclasses
import math
from abc import ABC, abstractmethod
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Generic

from rlrws.common.display import NO_COLOR, NO_CUE, DisplayCue, warning_cue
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
from rlrws.core.red_entry import accel_crossing_s, plan_crossing_s, red_entry

REST_MPS = 0.5
"""At or below this speed an ego is at rest (for `hold`): the speed that braking at the
yellow band's start takes away in one warning period under the paper's driver model (u = 10,
a = -u/20 = -0.5 m/s^2, for 1 s); the MPC's and the baseline's own notions are the same."""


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
        situation = Situation(now_s, ego, timing, status, reason)
        try:
            out = self._decide(situation)
        except Exception as exc:  # a bug or odd input must not silence the warning
            out = self._error_output(now_s, ego, current.phase, exc)
        return self._checked(situation, current.phase, out)

    @abstractmethod
    def _decide(self, situation: Situation) -> WarningOutput:
        """The warner's own decision where the checks let one be made."""

    @abstractmethod
    def _error_value(self, ego: VehicleState, phase: Phase) -> tuple[float, float] | None:
        """(value, advised acceleration) when `_decide` raised: the safe side for `phase`;
        None where there is none (the fallback is then shown uncoloured)."""

    @abstractmethod
    def _flag(self, reason: str) -> None:
        """Record the reason of an output without a decision (flagged, or `_decide` raised)
        in the diagnostics."""

    def _amend(self, reason: str) -> None:
        """The gate changed the decision's output: `reason` replaces the decision's reason in
        the diagnostics. By default recorded as `_flag` does (the decision's other
        diagnostics are dropped); a warner overrides it to keep them."""
        self._flag(reason)

    def _at_rest(self, ego: VehicleState) -> bool:
        """The ego is at rest (for `hold`): no faster than REST_MPS, unless a warner has its
        own notion of rest."""
        return ego.v_mps <= REST_MPS

    def _raised(self, ego: VehicleState, value: float, accel_mps2: float) -> tuple[float, float]:
        """(value, advised acceleration) of a decision raised to the safe side: at least the
        yellow band's start, no acceleration. A warner overrides it to advise what its value
        means (the driver model's braking, a step warning's full value)."""
        return max(value, self.settings.colors.yellow_from), min(accel_mps2, 0.0)

    def _passed(self) -> None:  # noqa: B027 - a hook: a warner without approach state
        """The ego is past the bar: forget what belonged to this approach (default: nothing)."""

    # --- the rule after every decision ----------------------------------------------------

    def _error_output(
        self, now_s: float, ego: VehicleState, phase: Phase, exc: Exception
    ) -> WarningOutput:
        """The FALLBACK of a decision that raised: the warner's safe value, or no advice."""
        safe = self._error_value(ego, phase)
        error = f"{type(exc).__name__}: {exc}"
        if safe is None:
            self._flag(f"fallback ({error}): no safe value, not coloured")
            return self._output(
                now_s, 0.0, 0.0, WarningStatus.FALLBACK, "fallback", "error", 0.0, cue=NO_CUE
            )
        self._flag(f"fallback ({error}): the safe side")
        value, accel = safe
        return self._output(now_s, value, accel, WarningStatus.FALLBACK, "fallback", "error", 0.0)

    def _checked(self, situation: Situation, phase: Phase, out: WarningOutput) -> WarningOutput:
        """`out` after the rule "never advise going into a red" (module docstring), with the
        reason of each change added to the diagnostics' reason."""
        timing, ego = situation.timing, situation.ego
        notes: list[str] = []
        value, accel, cue = out.value, out.advised_accel_mps2, None
        yellow_from = self.settings.colors.yellow_from
        if out.color != NO_COLOR and (value < yellow_from or accel > 0.0):
            hold = phase is not Phase.GREEN and self._at_rest(ego)
            entry = self._red_entry(situation, out)
            notes += [
                note
                for note in (
                    f"no_green: {timing.no_green}" if timing.no_green else None,
                    "hold" if hold else None,
                    entry,
                )
                if note is not None
            ]
            if notes:
                value, accel = self._raised(ego, value, accel)
                accel = 0.0 if hold else accel
            if out.status is WarningStatus.FALLBACK and value < yellow_from:
                notes.append("fallback not coloured: no fallback is green")
                value, accel, cue = 0.0, 0.0, NO_CUE
        if not notes:
            return out
        self._amend("; ".join([self.diagnostics.reason, *notes]))
        cue = cue or warning_cue(value, self.settings.colors)
        return dataclasses.replace(
            out, value=value, advised_accel_mps2=accel, color=cue.color, diameter=cue.diameter
        )

    def _red_entry(self, situation: Situation, out: WarningOutput) -> str | None:
        """Why `out` would take the ego into a red, or None: its plan (else the ego at its
        advised acceleration) reaches the bar when the light is certainly red."""
        now_s, ego = situation.now_s, situation.ego
        if out.plan_x_m:
            crossing_s = plan_crossing_s(out.plan_t_s, out.plan_x_m)
        else:
            crossing_s = accel_crossing_s(now_s, ego.x_m, ego.v_mps, out.advised_accel_mps2)
        if crossing_s is None:
            return None
        go_end_s = red_entry(situation.timing, now_s, crossing_s)
        if go_end_s is None:
            return None
        ends = (
            "the light is red now"
            if go_end_s == -math.inf
            else f"the permissive phase's latest end is {go_end_s - now_s:.1f} s"
        )
        return f"would enter on red: reaches the bar in {crossing_s - now_s:.1f} s, {ends}"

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
