"""Signal truth -> J2735 SPaT, the way a roadside unit stamps it.

Every end time is a TimeMark (tenths of a second in the UTC hour) of the instant the clock
maps the truth's end time to, and the intersection carries MinuteOfTheYear and DSecond of
the send time, so a receiver resolves the hour from the message itself (the hour rollover
is where real SPaT implementations break).
"""

from __future__ import annotations

from collections.abc import Callable
from datetime import datetime

from rlrws.common.types import Phase
from rlrws.j2735 import (
    IntersectionState,
    IntersectionStatus,
    MovementEvent,
    MovementPhaseState,
    MovementState,
    Spat,
)
from rlrws.j2735.timefields import ROLLOVER_WINDOW, TIME_MARK_UNKNOWN_2016, moy_and_dsecond
from rlrws.j2735.timefields import time_mark as to_time_mark
from rlrws.messages.truth import SignalGroupTruth, SignalTruth

#: The controller's phase -> the J2735 state a protected through movement shows.
PHASE_STATE: dict[Phase, MovementPhaseState] = {
    Phase.RED: MovementPhaseState.STOP_AND_REMAIN,
    Phase.YELLOW: MovementPhaseState.PROTECTED_CLEARANCE,
    Phase.GREEN: MovementPhaseState.PROTECTED_MOVEMENT_ALLOWED,
    Phase.UNKNOWN: MovementPhaseState.UNAVAILABLE,
}

MSG_COUNT_MODULO = 128
CACHED_GROUPS = 64
"""Signal-group states whose events a builder keeps: a group's truth stays the same for the
whole of a phase (its end times are absolute), so its SPaT events are built once a phase."""
_ROLLOVER_WINDOW_S = ROLLOVER_WINDOW.total_seconds()


class SpatBuilder:
    """Builds one SPaT per call from the latest signal truth; counts revisions 0..127.

    `max_events` bounds how many phases (the current one, then the plan) each group carries.
    """

    def __init__(
        self, intersection_id: int, utc_at: Callable[[float], datetime], max_events: int = 3
    ) -> None:
        self._intersection_id = intersection_id
        self._utc_at = utc_at
        self._max_events = max_events
        self._revision = 0
        self._cached_events: dict[
            SignalGroupTruth, tuple[tuple[float, ...], tuple[MovementEvent, ...]]
        ] = {}

    def _time_mark(self, end_s: float, now_s: float) -> int:
        """TimeMark of an end time; unknown when it is too far for the +-30 min hour rule."""
        if abs(end_s - now_s) >= _ROLLOVER_WINDOW_S:
            return TIME_MARK_UNKNOWN_2016
        return to_time_mark(self._utc_at(end_s))

    def _events(self, group: SignalGroupTruth, now_s: float) -> list[MovementEvent]:
        """The group's events: those built for an equal group, while every end time they
        name is still within the hour rule's window (the clock's UTC mapping is fixed, so
        the TimeMarks are the same), else built anew."""
        cached = self._cached_events.get(group)
        if cached is not None and _within_window(cached[0], now_s):
            return list(cached[1])
        events = self._build_events(group, now_s)
        ends = (
            group.min_end_s,
            group.max_end_s,
            group.likely_end_s,
            *(interval.end_s for interval in group.next[: self._max_events - 1]),
        )
        if _within_window(ends, now_s):
            if len(self._cached_events) >= CACHED_GROUPS:
                self._cached_events.clear()
            self._cached_events[group] = (ends, tuple(events))
        return events

    def _build_events(self, group: SignalGroupTruth, now_s: float) -> list[MovementEvent]:
        if group.state is Phase.UNKNOWN:
            return [MovementEvent(phase=MovementPhaseState.UNAVAILABLE)]
        events = [
            MovementEvent(
                phase=PHASE_STATE[group.state],
                min_end=self._time_mark(group.min_end_s, now_s),
                max_end=self._time_mark(group.max_end_s, now_s),
                likely_time=self._time_mark(group.likely_end_s, now_s),
            )
        ]
        for interval in group.next[: self._max_events - 1]:
            end = self._time_mark(interval.end_s, now_s)
            events.append(
                MovementEvent(
                    phase=PHASE_STATE[interval.state], min_end=end, max_end=end, likely_time=end
                )
            )
        return events

    def build(self, truth: SignalTruth, now_s: float) -> Spat:
        """The SPaT sent at `now_s` (the send time stamps moy/DSecond)."""
        moy, dsecond_ms = moy_and_dsecond(self._utc_at(now_s))
        states = [
            MovementState(signal_group=sg, events=self._events(group, now_s))
            for sg, group in sorted(truth.signal_groups.items())
        ]
        intersection = IntersectionState(
            id=self._intersection_id,
            revision=self._revision,
            states=states,
            status=IntersectionStatus.FIXED_TIME_OPERATION,
            moy=moy,
            timestamp_ms=dsecond_ms,
        )
        self._revision = (self._revision + 1) % MSG_COUNT_MODULO
        return Spat(intersections=[intersection], timestamp_moy=moy)


def _within_window(ends_s: tuple[float, ...], now_s: float) -> bool:
    """Every end time is within the hour rule's window of `now_s` (each has a TimeMark)."""
    return all(abs(end_s - now_s) < _ROLLOVER_WINDOW_S for end_s in ends_s)
