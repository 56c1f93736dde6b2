"""The warner's conflict monitor: a SPaT whose states contradict its MAP or whose timing breaks
its own promises, as a conflict monitor (jpo-conflictmonitor's SignalStateConflict and
TimeChangeDetails events) finds it.

Every SPaT the shell takes is checked against the previous one of its intersection (the
newest before it in the order of their own time stamps: a link that reorders SPaTs must not
make a stream that is right look wrong) and that intersection's MAP:

- **conflicting greens**: two signal groups whose movements cross (`rlrws.j2735.conflicts`,
  computed from the MAP's lanes once per MAP revision) permitted at once, at least one of them
  protected, neither giving way by construction (the rule and why: that module's doc);
- **end jump**: a signal group showing the same state in consecutive SPaTs whose minEndTime
  moved earlier, or whose maxEndTime moved later, by more than `end_jump_s`; in a clearance
  (yellow) state, either moved either way. TimeMarks are absolute, so an end that holds keeps
  its TimeMark while time passes: a minEndTime is the earliest the phase may end (an actuated
  green's grows as it is extended, it never comes back), a maxEndTime the latest (it may only
  come nearer), a yellow's length is fixed. likelyTime is an estimate and may move (J2735
  gives it a confidence); it is not checked;
  A red without maxEndTime has an unknown end (a red that lasts, `PhaseEvent.end_s`, as
  deployments send it: minEndTime at the SPaT's own stamp): its minEndTime promises nothing
  the warner uses, so it is not judged;
- **skipped yellow**: a group going from a green (protected or permissive movement allowed)
  straight to a red (stop-and-remain, stop-then-proceed) between two SPaTs stamped less than
  `min_yellow_s` apart (a yellow can have been missed only in a longer gap), or one SPaT
  listing a green whose next event is a red (seen at the SPaT that announces it, before the
  green ends);
- **contradiction**: a group whose state, in the order of the SPaTs' own time stamps over
  those that arrived within `contradiction_window_s`, returns to a state it had left (A, B,
  A): a second sender beside the real one (`rlrws.app.contradiction`, the rule and why a
  reordered, delayed or duplicated stream does not break it).

A SPaT caught in any of these makes its intersection `degraded` ("inconsistent") with the
reason, and it stays so until its SPaTs have been consistent for `stable_s`: a sender that
broke a promise once is not believed again at its next message.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from dataclasses import dataclass, field
from datetime import datetime

from pydantic import ConfigDict, Field

from rlrws.app.contradiction import OwnTimeOrder, own_time_s
from rlrws.app.intersections import IntersectionStore
from rlrws.common.settings_file import StrictNumbers
from rlrws.j2735 import IntersectionRef, IntersectionState, MovementEvent, MovementPhaseState, Spat
from rlrws.j2735.conflicts import PERMITTED, Crossing, conflict, crossings
from rlrws.j2735.messages import IntersectionGeometry
from rlrws.j2735.timefields import TENTHS_PER_HOUR, TIME_MARK_LEAP_LAST, TIME_MARK_UNKNOWN_2016

_CLEARANCE = frozenset(
    {MovementPhaseState.PROTECTED_CLEARANCE, MovementPhaseState.PERMISSIVE_CLEARANCE}
)
_GREEN = frozenset(
    {MovementPhaseState.PROTECTED_MOVEMENT_ALLOWED, MovementPhaseState.PERMISSIVE_MOVEMENT_ALLOWED}
)
_RED = frozenset({MovementPhaseState.STOP_AND_REMAIN, MovementPhaseState.STOP_THEN_PROCEED})


class MonitorSettings(StrictNumbers):
    """The conflict monitor's checks and bounds (`docs/faults.md`, "Detection")."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    conflicting_greens: bool = Field(
        True,
        description="check that no two crossing movements of the MAP are permitted at once "
        "(off: for a MAP whose lanes do not show where its movements run)",
    )
    end_jump_s: float | None = Field(
        0.5,
        gt=0,
        description="a current phase's minEndTime may move earlier, its maxEndTime later (a "
        "yellow's either way) by this much between consecutive SPaTs; judgement: above the "
        "0.1 s TimeMark step and the jitter of an RSU that turns a controller's countdown into "
        "TimeMarks, below what moves a decision (7 m at 15 m/s); null: not checked",
    )
    min_yellow_s: float | None = Field(
        3.0,
        gt=0,
        description="a green followed by a red in SPaTs stamped less than this apart skipped "
        "its yellow (MUTCD 4D.26: a yellow change interval lasts at least 3 s); null: not "
        "checked",
    )
    contradiction_window_s: float | None = Field(
        1.5,
        gt=0,
        le=2.0,
        description="SPaTs of one intersection that arrived within this are put in the "
        "order of their own time stamps, and a group whose state returns to one it had left "
        "(A, B, A) contradicts itself: a second sender. Argued: longer than the 1.5 s two "
        "senders' accepted stamps may lie apart (spat_timing.lag_bound_s 1 s behind, "
        "staleness.spat_clock_tolerance_s 0.5 s ahead), so their SPaTs interleave; short "
        "enough that the stamps it holds (at most 1 s more apart, the lag bound) stay below "
        "the 3 s a real return takes (a whole yellow, MUTCD 4D.26). At most 2 s: beyond, a "
        "real cycle could be mistaken for one; null: not checked",
    )
    stable_s: float = Field(
        2.0,
        ge=0,
        description="an intersection caught inconsistent stays degraded until its SPaTs have "
        "been consistent for this long; judgement: 20 SPaTs at J2735's 10 Hz, two warnings, "
        "so a sender that repeats its defect at least every 2 s never gets advice shown, and "
        "one defect costs at most three warnings",
    )


def _tenths(tm: int | None) -> int | None:
    """A TimeMark as tenths in its hour (None: absent, unknown or reserved; a leap second
    folds onto the end of the hour, as `rlrws.j2735.timefields` reads it)."""
    if tm is None or tm == TIME_MARK_UNKNOWN_2016 or not 0 <= tm <= TIME_MARK_LEAP_LAST:
        return None
    return min(tm, TENTHS_PER_HOUR)


def moved_s(before: int | None, after: int | None) -> float | None:
    """How far a TimeMark moved from `before` to `after` in seconds (positive: later), over
    the top of the hour as well (consecutive SPaTs are well within half an hour); None when
    either is not a time."""
    a, b = _tenths(before), _tenths(after)
    if a is None or b is None:
        return None
    half = TENTHS_PER_HOUR // 2
    return ((b - a + half) % TENTHS_PER_HOUR - half) / 10.0


def end_jump(group: int, before: MovementEvent, after: MovementEvent, bound_s: float) -> str | None:
    """Why `after` (the group's current phase in a SPaT) breaks what `before` (the same phase
    in the previous SPaT) promised about its end, or None (module doc)."""
    if before.phase is not after.phase:
        return None
    clearance = after.phase in _CLEARANCE
    if after.phase in _RED and after.max_end is None:
        return None  # a red of unknown end: its minEndTime promises nothing (module doc)
    # the sign of a move that breaks the promise: a minimum end earlier, a maximum end later
    for name, then, now, broken_sign in (
        ("minEndTime", before.min_end, after.min_end, -1.0),
        ("maxEndTime", before.max_end, after.max_end, 1.0),
    ):
        moved = moved_s(then, now)
        if moved is None or abs(moved) <= bound_s + 1e-9:
            continue
        if clearance or moved * broken_sign > 0:
            direction = "later" if moved > 0 else "earlier"
            return (
                f"spat end jump: signal group {group} {after.phase} {name} moved "
                f"{abs(moved):.1f} s {direction} (at most {bound_s:g} s)"
            )
    return None


def skipped_yellow(
    group: int, before: MovementEvent, after: MovementEvent, gap_s: float, min_yellow_s: float
) -> str | None:
    """Why a group's change from `before` to `after` over `gap_s` skipped its yellow, or None."""
    if before.phase in _GREEN and after.phase in _RED and gap_s < min_yellow_s:
        return (
            f"spat skipped yellow: signal group {group} went from {before.phase} to "
            f"{after.phase} in {gap_s:.1f} s"
        )
    return None


def listed_without_yellow(group: int, events: Sequence[MovementEvent]) -> str | None:
    """Why a group's event list (its current phase, then the ones it announces) skips a
    yellow: a green whose next event is a red, or None."""
    for now, then in itertools.pairwise(events):
        if now.phase in _GREEN and then.phase in _RED:
            return (
                f"spat skipped yellow: signal group {group} announces {then.phase} right "
                f"after {now.phase}"
            )
    return None


def conflicting_greens(
    crossing_pairs: tuple[Crossing, ...], states: dict[int, MovementPhaseState]
) -> str | None:
    """Why the SPaT's states contradict its MAP's crossings, naming the two groups, or None."""
    found = conflict(crossing_pairs, states)
    if found is None:
        return None
    a, b = found.first, found.second
    return (
        f"spat conflict: signal groups {a.signal_group} and {b.signal_group} permitted at once "
        f"({states[a.signal_group]}, {states[b.signal_group]}) on crossing movements "
        f"({a}, {b})"
    )


@dataclass
class _Watch:
    """What the monitor holds of one intersection."""

    own_s: float | None = None  # the own time of the newest SPaT (its stamp, `own_time_s`)
    current: dict[int, MovementEvent] = field(default_factory=dict)  # its phases by group
    suspect: tuple[float, str] | None = None  # (last inconsistent SPaT's arrival, why)
    geometry: IntersectionGeometry | None = None
    crossings: tuple[Crossing, ...] = ()
    order: OwnTimeOrder | None = None  # the SPaTs in their own time (contradiction rule)


class ConflictMonitor:
    """Checks every SPaT taken against the newest one of its intersection (in the order of
    their own time stamps: a SPaT stamped before it, late on the link, is judged against its
    neighbours in that order by the contradiction rule) and the MAP held for it; holds per
    intersection only what the store holds (`IntersectionStore`)."""

    def __init__(self, settings: MonitorSettings | None = None) -> None:
        self._settings = settings or MonitorSettings()
        self._watch: dict[IntersectionRef, _Watch] = {}

    def on_spat(
        self, spat: Spat, now_s: float, store: IntersectionStore, arrived_utc: datetime
    ) -> None:
        """A SPaT that arrived at `now_s` (`arrived_utc` on the UTC clock, which its own
        stamps are read against); only its intersections the store took are checked, against
        the MAP the store holds for each."""
        for state in spat.intersections:
            heard = store.spat(state.ref)
            if heard is None or heard.message.intersections[0] is not state:
                continue  # refused (a full store)
            held_map = store.map(state.ref)
            geometry = held_map.message.intersections[0] if held_map is not None else None
            watch = self._watch.setdefault(state.ref, _Watch())
            self._check(watch, state, now_s, own_time_s(spat, state, arrived_utc), geometry)
        self._watch = {r: w for r, w in self._watch.items() if store.spat(r) is not None}

    def reason(self, ref: IntersectionRef) -> str | None:
        """Why the intersection's SPaT is not to be trusted now (None: it is)."""
        watch = self._watch.get(ref)
        return watch.suspect[1] if watch is not None and watch.suspect is not None else None

    def _check(
        self,
        watch: _Watch,
        state: IntersectionState,
        now_s: float,
        own_s: float,
        geometry: IntersectionGeometry | None,
    ) -> None:
        current = {s.signal_group: s.events[0] for s in state.states if s.events}
        window_s = self._settings.contradiction_window_s
        if window_s is not None and watch.order is None:
            watch.order = OwnTimeOrder(window_s)
        why, late = None, False
        if watch.order is not None:  # the contradiction rule (rlrws.app.contradiction)
            watch.order.expire(now_s)
            newest_s = watch.order.newest_s
            late = newest_s is not None and own_s < newest_s
            why = watch.order.heard(own_s, current, now_s, self._ends if late else None)
        if why is None:
            why = self._inconsistency(watch, current, own_s, geometry, late)
        if why is None and self._settings.min_yellow_s is not None:
            why = next(
                (w for s in state.states if (w := listed_without_yellow(s.signal_group, s.events))),
                None,
            )
        if not late:
            watch.own_s, watch.current = own_s, current
        if why is not None:
            watch.suspect = (now_s, why)
        elif watch.suspect is not None and now_s - watch.suspect[0] >= self._settings.stable_s:
            watch.suspect = None

    def _ends(self, group: int, before: MovementEvent, after: MovementEvent) -> str | None:
        """The end-jump rule on a group's phase `before` then `after` (None: not checked)."""
        bound_s = self._settings.end_jump_s
        return None if bound_s is None else end_jump(group, before, after, bound_s)

    def _inconsistency(
        self,
        watch: _Watch,
        current: dict[int, MovementEvent],
        own_s: float,
        geometry: IntersectionGeometry | None,
        late: bool,
    ) -> str | None:
        """Conflicting greens; then, unless the SPaT is `late`, end jumps and skipped yellows
        against the newest SPaT before it."""
        s = self._settings
        if s.conflicting_greens and geometry is not None:
            states = {g: e.phase for g, e in current.items() if e.phase in PERMITTED}
            why = conflicting_greens(self._crossings(watch, geometry), states)
            if why is not None:
                return why
        if watch.own_s is None or late:
            return None
        gap_s = own_s - watch.own_s
        for group, after in current.items():
            before = watch.current.get(group)
            if before is None:
                continue
            why = None
            if s.end_jump_s is not None:
                why = end_jump(group, before, after, s.end_jump_s)
            if why is None and s.min_yellow_s is not None:
                why = skipped_yellow(group, before, after, gap_s, s.min_yellow_s)
            if why is not None:
                return why
        return None

    @staticmethod
    def _crossings(watch: _Watch, geometry: IntersectionGeometry) -> tuple[Crossing, ...]:
        """The MAP's crossings, computed again only when its geometry changed."""
        if watch.geometry is not geometry and watch.geometry != geometry:
            watch.crossings = crossings(geometry)
        watch.geometry = geometry
        return watch.crossings
