"""A SPaT stream that contradicts itself: a second sender beside the real one.

A sender beside an intersection's RSU (forged SPaTs, a second source) makes the warner hold
whichever SPaT arrived last: red and green of one intersection alternating every 10 ms show
the ego either. Each SPaT is plausible on its own; together they are not, because one signal
group shows one state at a time.

The rule: an intersection's SPaTs that arrived within `MonitorSettings.contradiction_window_s`
are put in the order of their **own time stamps** (moy + DSecond; a SPaT without a DSecond of
its own by its arrival on the same UTC clock), and a signal group whose state, in that order,
returns to a state it had left (A, B, then A again) contradicts itself. Why this rule:

- **Own time, not arrival.** A link delays SPaTs unequally (jitter), holds some back while
  later ones overtake (reordering) or delivers one twice (duplication): in arrival order a
  real stream at a phase change reads green, yellow, green, yellow. In the order of its own
  stamps it reads as the controller showed it, and a copy sits next to its original with the
  same state. A second sender's stamps run on a clock of their own, but the shell already
  degrades a SPaT stamped more than `spat_timing.lag_bound_s` (1 s) behind its arrival or
  `staleness.spat_clock_tolerance_s` (0.5 s) ahead (`rlrws.app.consistency`), so the two
  streams' stamps lie within 1.5 s of each other and interleave in a window longer than that.
- **A return, not a change.** A real stream changes state at every phase change, possibly
  in two SPaTs a few ms apart (J2735 allows a SPaT sent on a change besides the periodic
  ones), so neither a change nor a short send interval is a contradiction. A return to a
  state is: leaving a green and coming back to it takes at least a whole yellow (MUTCD
  4D.26: 3 s at least) and a red, coming back to a red or a yellow at least a green and a
  yellow. A real stream's SPaTs that arrived within a 1.5 s window carry stamps at most
  2.5 s apart (1.5 s, and delays that differ by up to the 1 s lag bound: a later one is
  degraded anyway), less than any return takes.
- **The revision does not part streams.** J2735's revision (MsgCount) is the sender's: the
  rig's RSU counts it at every SPaT, a second sender picks any; states that contradict each
  other do so whatever revision each SPaT carries. The intersection (region, id) is what
  is compared, so two RSUs of different intersections never meet here.
- **Timing** that contradicts (the same state with other end times from each sender) is
  judged in the same order: a SPaT stamped no earlier than every one held is compared with
  the newest before it (the monitor's end-jump rule), one stamped before one held (late on
  the link, or a second sender stamping behind the real one) with its neighbours of the
  same state (`rlrws.app.monitor.end_jump`). Two senders' ends alternate in that order,
  and one of the two moves breaks a promise (a minimum end earlier or a maximum later, a
  yellow's either way).
- A state `unavailable` says nothing about the signals and contradicts nothing: it is left
  out.

After a contradiction the intersection's window starts again from the SPaT that found it:
which of the two senders is real cannot be told, and a second sender that goes on is found
again within its next SPaTs. At most `MAX_HELD` SPaTs are held per intersection (the latest
arrivals), so a flood costs bounded memory and time.
"""

from __future__ import annotations

import bisect
from collections import Counter, deque
from collections.abc import Callable
from datetime import datetime

from rlrws.app.consistency import intersection_stamp
from rlrws.j2735 import IntersectionState, MovementEvent, MovementPhaseState, Spat
from rlrws.j2735.timefields import DSECOND_LEAP_LAST

MAX_HELD = 512
"""SPaTs held per intersection at most: a window of 1.5 s of a real stream (10 Hz) and a
second sender at 100 Hz is 165; beyond the bound the earliest arrivals are forgotten."""

_Key = tuple[float, int]  # (own time in POSIX seconds, arrival sequence number)


def own_time_s(spat: Spat, inter: IntersectionState, arrived_utc: datetime) -> float:
    """An intersection's own time (moy + DSecond) in POSIX seconds; its arrival
    (`arrived_utc`) when it carries no DSecond of its own (a minute alone orders nothing)."""
    ms = inter.timestamp_ms
    stamp = (
        intersection_stamp(spat, inter, arrived_utc)
        if ms is not None and 0 <= ms <= DSECOND_LEAP_LAST
        else None
    )
    return (stamp or arrived_utc).timestamp()


Ends = Callable[[int, MovementEvent, MovementEvent], str | None]
"""Why a group's phase, `before` then `after` in own time order, breaks what it promised
about its end (`rlrws.app.monitor.end_jump`), or None."""


class OwnTimeOrder:
    """One intersection's recently arrived SPaTs' current phases, in the order of their own
    time.

    Held without a contradiction, each group's entries of one state are contiguous in that
    order; so a new entry contradicts the held ones exactly when it lands between two entries
    of another same state, or its state is held already but not next to it."""

    def __init__(self, window_s: float) -> None:
        self._window_s = window_s
        self._order: list[_Key] = []  # sorted
        self._arrivals: deque[tuple[float, _Key]] = deque()  # (arrived_s, key) as arrived
        self._events: dict[_Key, dict[int, MovementEvent]] = {}
        self._held: Counter[tuple[int, MovementPhaseState]] = Counter()
        self._count = 0

    def heard(
        self,
        own_s: float,
        current: dict[int, MovementEvent],
        now_s: float,
        ends: Ends | None = None,
    ) -> str | None:
        """Take a SPaT stamped `own_s` with each group's current phase, arrived at `now_s`;
        why it contradicts the SPaTs held (module doc): a state that returns, else, with
        `ends`, its phases' ends against those of its neighbours of the same state. None: it
        does not contradict them. `expire(now_s)` first."""
        events = {g: e for g, e in current.items() if e.phase is not MovementPhaseState.UNAVAILABLE}
        key = (own_s, self._count)
        self._count += 1
        why = self._contradiction(bisect.bisect(self._order, key), own_s, events, ends)
        if why is not None:
            for _, held in self._arrivals:
                self._forget(held)
            self._arrivals.clear()
        bisect.insort(self._order, key)
        self._arrivals.append((now_s, key))
        self._events[key] = events
        self._held.update((g, e.phase) for g, e in events.items())
        return why

    def expire(self, now_s: float) -> None:
        """Forget the SPaTs that arrived more than the window before `now_s`, and the
        earliest arrivals beyond `MAX_HELD - 1` (room for one more)."""
        while self._arrivals and (
            self._arrivals[0][0] < now_s - self._window_s or len(self._arrivals) >= MAX_HELD
        ):
            self._forget(self._arrivals.popleft()[1])

    @property
    def newest_s(self) -> float | None:
        """The latest own time held (None: none held)."""
        return self._order[-1][0] if self._order else None

    def _forget(self, key: _Key) -> None:
        del self._order[bisect.bisect_left(self._order, key)]
        self._held.subtract((g, e.phase) for g, e in self._events.pop(key).items())

    def _contradiction(
        self, at: int, own_s: float, events: dict[int, MovementEvent], ends: Ends | None
    ) -> str | None:
        """Why `events`, to go at position `at` of the order, contradict (class doc)."""
        for group, event in events.items():
            before = self._nearest(group, range(at - 1, -1, -1))
            after = self._nearest(group, range(at, len(self._order)))
            if event.phase not in (before and before[1].phase, after and after[1].phase):
                why = self._returned(group, event.phase, own_s, at, before, after)
            elif ends is None:
                why = None  # next to its own state's entries
            else:  # its ends against its neighbours' in the same state, earlier one first
                pairs = [(before, (own_s, event)), ((own_s, event), after)]
                why = next(
                    (
                        w
                        for first, then in pairs
                        if first and then and first[1].phase is then[1].phase
                        if (w := ends(group, first[1], then[1]))
                    ),
                    None,
                )
            if why is not None:
                return why
        return None

    def _returned(
        self,
        group: int,
        state: MovementPhaseState,
        own_s: float,
        at: int,
        before: tuple[float, MovementEvent] | None,
        after: tuple[float, MovementEvent] | None,
    ) -> str | None:
        """Why `state`, at position `at` between neighbours of other states, is a return:
        held already beyond one of them, or splitting a run of one other state."""
        if self._held[(group, state)] > 0:
            earlier = self._nearest(group, range(at - 1, -1, -1), state)
            if earlier is not None and before is not None:
                return _flip(group, (state, before[1].phase, state), own_s - earlier[0])
            later = self._nearest(group, range(at, len(self._order)), state)
            if later is not None and after is not None:
                return _flip(group, (state, after[1].phase, state), later[0] - own_s)
        if before is not None and after is not None and before[1].phase is after[1].phase:
            return _flip(group, (before[1].phase, state, after[1].phase), after[0] - before[0])
        return None

    def _nearest(
        self, group: int, indices: range, state: MovementPhaseState | None = None
    ) -> tuple[float, MovementEvent] | None:
        """The first entry over `indices` that lists `group` (in `state`, if given): its own
        time and the group's phase."""
        for i in indices:
            key = self._order[i]
            found = self._events[key].get(group)
            if found is not None and (state is None or found.phase is state):
                return key[0], found
        return None


def _flip(
    group: int,
    states: tuple[MovementPhaseState, MovementPhaseState, MovementPhaseState],
    apart_s: float,
) -> str:
    first, then, again = states
    return (
        f"spat contradiction: signal group {group} {first}, then {then}, then {again} again "
        f"in SPaTs stamped {apart_s:.2f} s apart (in their own time order: a second sender)"
    )
