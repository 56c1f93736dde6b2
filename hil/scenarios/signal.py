"""Fixed-time signal plan of a scenario and the timeline of each signal group.

A plan is a cycle of phases; each phase gives green to some signal groups, then yellow, then
all-red. The same plan drives SUMO's traffic light (as a tlLogic program) and the SPaT end
times the rig publishes, so both come from one definition. An extra RSU's intersection is in
no SUMO network: its truth is its plan's alone (`plan_truth`). Fixed time means the end times are
known exactly: min, max and likely end are equal.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from pydantic import ConfigDict, Field, model_validator

from rlrws.common.settings_file import StrictNumbers
from rlrws.common.types import Phase
from rlrws.messages.truth import PhaseInterval, SignalGroupTruth, SignalTruth

_EPS = 1e-9


MAX_INTERVAL_S = 3600.0
"""The longest green, yellow or all-red: an hour, the farthest end a SPaT's TimeMark states
(tenths of a second within the hour, J2735); SUMO counts a phase in integer milliseconds, and
a longer interval than the longest run (`hil.scenarios.model.MAX_DURATION_S`) shows nothing
more."""


class SignalPhase(StrictNumbers):
    """One phase: its signal groups get green, then yellow; then every group is red."""

    model_config = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False)

    signal_groups: list[int] = Field(min_length=1)
    green_s: float = Field(gt=0, le=MAX_INTERVAL_S)
    yellow_s: float = Field(gt=0, le=MAX_INTERVAL_S)
    all_red_s: float = Field(ge=0, le=MAX_INTERVAL_S)

    @property
    def duration_s(self) -> float:
        return self.green_s + self.yellow_s + self.all_red_s


@dataclass(frozen=True, slots=True)
class GroupInterval:
    """One state of one signal group over [start_s, end_s), in scenario seconds."""

    state: Phase
    start_s: float
    end_s: float


class SignalPlan(StrictNumbers):
    """A fixed-time cycle. `cycle_position_at_t0_s` is how far into the cycle the controller is
    at scenario t = 0 (0 = start of the first phase's green)."""

    model_config = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False)

    phases: list[SignalPhase] = Field(min_length=1)
    cycle_position_at_t0_s: float = Field(0.0, ge=0)

    @model_validator(mode="after")
    def _check(self) -> SignalPlan:
        seen: set[int] = set()
        for phase in self.phases:
            for sg in phase.signal_groups:
                if sg in seen:
                    raise ValueError(f"signal group {sg} is in more than one phase")
                seen.add(sg)
        if self.cycle_position_at_t0_s >= self.cycle_s:
            raise ValueError(
                f"cycle_position_at_t0_s {self.cycle_position_at_t0_s} must be below the cycle "
                f"length {self.cycle_s} s"
            )
        return self

    @property
    def cycle_s(self) -> float:
        return sum(p.duration_s for p in self.phases)

    @property
    def signal_groups(self) -> set[int]:
        return {sg for p in self.phases for sg in p.signal_groups}

    def steps(self) -> list[tuple[dict[int, Phase], float]]:
        """The controller's steps in cycle order: (state of every group, duration_s).

        Zero-length all-red steps are left out (SUMO rejects zero-duration phases).
        """
        groups = self.signal_groups
        out: list[tuple[dict[int, Phase], float]] = []
        for phase in self.phases:
            own = set(phase.signal_groups)
            for lit, duration in ((Phase.GREEN, phase.green_s), (Phase.YELLOW, phase.yellow_s)):
                out.append(({sg: lit if sg in own else Phase.RED for sg in groups}, duration))
            if phase.all_red_s > 0:
                out.append(({sg: Phase.RED for sg in groups}, phase.all_red_s))
        return out

    def step_at(self, t_s: float) -> tuple[int, float]:
        """Index into `steps()` active at scenario time t_s and the time it ends."""
        steps = self.steps()
        cycle_start_s = -self.cycle_position_at_t0_s
        cycle_start_s += math.floor((t_s - cycle_start_s) / self.cycle_s) * self.cycle_s
        start_s = cycle_start_s
        for index, (_, duration) in enumerate(steps):
            if t_s < start_s + duration:
                return index, start_s + duration
            start_s += duration
        return 0, start_s + steps[0][1]  # rounding put t_s at the cycle's very end

    def group_intervals(self, sg: int, t_s: float, count: int = 3) -> list[GroupInterval]:
        """The interval of group `sg` at t_s and the `count - 1` that follow.

        Intervals are taken as (start, end], SUMO's convention: the state SUMO reports after
        the step ending at t_s is the one that governed that step, so a switch at 18.0 s shows
        from the step ending at 18.1 s on. (`GroupTimeline` gives the same, each cycle's
        intervals worked out once.)
        """
        return GroupTimeline(self, sg).intervals(t_s, count)


class GroupTimeline:
    """One signal group's intervals under a plan, cycle after cycle, and its truth.

    The rig asks for every group's intervals and truth at every SUMO step (40 times a
    simulated second), and they change only at the group's switches: each cycle's intervals
    are worked out once, and each interval's truth is built once per state SUMO shows."""

    _MAX_CACHED = 64
    """Cycles (and truths) kept: a run moves forward, so only the latest few are asked for
    again."""

    def __init__(self, plan: SignalPlan, sg: int) -> None:
        if sg not in plan.signal_groups:
            raise KeyError(f"signal group {sg} is not in the plan ({sorted(plan.signal_groups)})")
        phase_start_s = 0.0
        own: SignalPhase | None = None
        for phase in plan.phases:
            if sg in phase.signal_groups:
                own = phase
                break
            phase_start_s += phase.duration_s
        assert own is not None
        self._own = own
        self._cycle_s = plan.cycle_s
        self._red_s = self._cycle_s - own.green_s - own.yellow_s
        self._green_ref_s = phase_start_s - plan.cycle_position_at_t0_s
        self._cycles: dict[tuple[float, int], list[GroupInterval]] = {}
        self._truths: dict[tuple[Phase, float, int, int], SignalGroupTruth] = {}

    def intervals(self, t_s: float, count: int = 3) -> list[GroupInterval]:
        """As `SignalPlan.group_intervals` of this group."""
        intervals, current, _green0_s = self._at(t_s, count)
        return intervals[current : current + count]

    def truth(self, state: Phase, t_s: float, count: int = 3) -> SignalGroupTruth:
        """`group_truth(state, self.intervals(t_s, count))`, built once per interval and
        state."""
        intervals, current, green0_s = self._at(t_s, count)
        key = (state, green0_s, current, count)
        truth = self._truths.get(key)
        if truth is None:
            if len(self._truths) >= self._MAX_CACHED:
                self._truths.clear()
            truth = group_truth(state, intervals[current : current + count])
            self._truths[key] = truth
        return truth

    def _at(self, t_s: float, count: int) -> tuple[list[GroupInterval], int, float]:
        """The intervals from the start of the group's own cycle (at its green) that contains
        t_s, the index of the one at t_s, and that cycle's start."""
        cycle = self._cycle_s
        green0_s = self._green_ref_s
        green0_s += (math.ceil((t_s - green0_s) / cycle - _EPS) - 1) * cycle
        out = self._cycles.get((green0_s, count))
        if out is None:
            out = []
            start = green0_s
            while len(out) < count + 3:
                for state, duration in (
                    (Phase.GREEN, self._own.green_s),
                    (Phase.YELLOW, self._own.yellow_s),
                    (Phase.RED, self._red_s),
                ):
                    if duration > 0:
                        out.append(GroupInterval(state, start, start + duration))
                    start += duration
            if len(self._cycles) >= self._MAX_CACHED:
                self._cycles.clear()
            self._cycles[(green0_s, count)] = out
        current = next(i for i, iv in enumerate(out) if t_s <= iv.end_s + _EPS)
        return out, current, green0_s


def group_truth(state: Phase, intervals: list[GroupInterval]) -> SignalGroupTruth:
    """One group's truth: its state now, the end of the current interval (fixed time: min,
    max and likely end are equal) and the intervals after it."""
    now = intervals[0]
    return SignalGroupTruth(
        state=state,
        min_end_s=now.end_s,
        max_end_s=now.end_s,
        likely_end_s=now.end_s,
        next=tuple(
            PhaseInterval(state=iv.state, start_s=iv.start_s, end_s=iv.end_s)
            for iv in intervals[1:]
        ),
    )


def plan_truth(
    plan: SignalPlan, t_s: float, utc: str, tls_id: str, ego_signal_group: int
) -> SignalTruth:
    """The `truth/signal` sample of a controller running `plan` alone, at scenario time t_s
    (each group's state is its plan interval's, as SUMO's would be)."""
    groups = {}
    for sg in sorted(plan.signal_groups):
        intervals = plan.group_intervals(sg, t_s)
        groups[sg] = group_truth(intervals[0].state, intervals)
    return SignalTruth(
        t_s=t_s,
        utc=utc,
        tls_id=tls_id,
        phase_index=plan.step_at(t_s - _EPS)[0],  # (start, end], as group_intervals
        ego_signal_group=ego_signal_group,
        signal_groups=groups,
    )
