"""SPaT -> the warner's SignalTiming: one signal group's events on the warner's clock.

The hour of every TimeMark is resolved from the SPaT's own time fields (the intersection's
moy and DSecond, else the SPAT-level MinuteOfTheYear), never from the receiver's clock.
"""

from __future__ import annotations

from collections.abc import Callable
from datetime import datetime

from rlrws.common.types import Phase, PhaseEvent, SignalTiming
from rlrws.j2735.messages import IntersectionState, IntersectionStatus, MovementPhaseState, Spat
from rlrws.j2735.timefields import moy_dsecond_to_utc, resolve_year, time_mark_to_utc

#: J2735 movement phase -> the warner's phase. pre-Movement (red+amber in the EU: the green
#: is about to start) and caution-Conflicting-Traffic (flashing yellow: proceed with caution,
#: no stop obligation) count as GREEN: neither is a red that can be run.
PHASE_OF: dict[MovementPhaseState, Phase] = {
    MovementPhaseState.UNAVAILABLE: Phase.UNKNOWN,
    MovementPhaseState.DARK: Phase.UNKNOWN,
    MovementPhaseState.STOP_THEN_PROCEED: Phase.RED,
    MovementPhaseState.STOP_AND_REMAIN: Phase.RED,
    MovementPhaseState.PRE_MOVEMENT: Phase.GREEN,
    MovementPhaseState.PERMISSIVE_MOVEMENT_ALLOWED: Phase.GREEN,
    MovementPhaseState.PROTECTED_MOVEMENT_ALLOWED: Phase.GREEN,
    MovementPhaseState.PERMISSIVE_CLEARANCE: Phase.YELLOW,
    MovementPhaseState.PROTECTED_CLEARANCE: Phase.YELLOW,
    MovementPhaseState.CAUTION_CONFLICTING_TRAFFIC: Phase.GREEN,
}


def spat_reference_utc(
    intersection: IntersectionState, year: int, spat_moy: int | None = None
) -> datetime | None:
    """The instant the intersection's SPaT speaks of: its moy + DSecond in `year` (falling
    back to the SPAT-level MinuteOfTheYear). `year` is the year of that minute: take it from
    the receiver's clock with `resolve_year`/`spat_year`. None when no minute is known."""
    moy = intersection.moy if intersection.moy is not None else spat_moy
    return moy_dsecond_to_utc(moy, intersection.timestamp_ms, year)


def spat_year(spat: Spat, intersection_id: int, receiver_utc: datetime) -> int:
    """The year of the SPaT's MinuteOfTheYear, from the receiver's clock date only."""
    inter = _intersection(spat, intersection_id)
    moy = inter.moy if inter is not None and inter.moy is not None else spat.timestamp_moy
    return resolve_year(moy, receiver_utc) if moy is not None else receiver_utc.year


def movement_timing(
    spat: Spat,
    intersection_id: int,
    signal_group: int,
    year: int,
    to_clock_s: Callable[[datetime], float],
    stamp_s: float,
) -> SignalTiming | None:
    """The signal group's events with end times on the warner's clock, or None when the SPaT
    has no such intersection/group, no time reference, or says SPaT is not valid now."""
    inter = _intersection(spat, intersection_id)
    if inter is None or inter.status & IntersectionStatus.NO_VALID_SPAT_IS_AVAILABLE_AT_THIS_TIME:
        return None
    state = next((s for s in inter.states if s.signal_group == signal_group), None)
    reference = spat_reference_utc(inter, year, spat.timestamp_moy)
    if state is None or reference is None:
        return None

    def clock_s(tm: int | None) -> float | None:
        utc = time_mark_to_utc(tm, reference) if tm is not None else None
        return to_clock_s(utc) if utc is not None else None

    events = tuple(
        PhaseEvent(
            phase=PHASE_OF[ev.phase],
            min_end_s=clock_s(ev.min_end),
            max_end_s=clock_s(ev.max_end),
            likely_end_s=clock_s(ev.likely_time),
        )
        for ev in state.events
    )
    return SignalTiming(stamp_s=stamp_s, events=events)


def _intersection(spat: Spat, intersection_id: int) -> IntersectionState | None:
    return next((i for i in spat.intersections if i.id == intersection_id), None)
