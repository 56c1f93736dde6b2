"""SPaT -> the warner's SignalTiming: one signal group's events on the warner's clock.

A TimeMark is tenths of a second within an hour that is not on the wire. The hour comes from
the SPaT's own time fields (the intersection's moy and DSecond, else the SPAT-level
MinuteOfTheYear) where it has them; a SPaT without any (CDOT's default sender) is resolved
against the receiver's own UTC clock at arrival, as J2735 intends, the TimeMark taken in the
hour that puts it within +-30 min of that clock (hour rollover). `SpatReference.source` says
which, for the warner's diagnostics.

What the end times mean is J2735's TimeChangeDetails as deployments send it (the rules are
written down in docs/protocol.md, "Timing as the warner reads it"): minEndTime is the earliest
end (mandatory), maxEndTime the latest, likelyTime the best prediction with its confidence
(TimeIntervalConfidence). A likelyTime whose confidence is below the warner's setting is
dropped (the phase then ends on its safe side, `PhaseEvent.end_s`); one sent without a
confidence is kept, as most senders (and the rig's RSU) send none. Preemption or priority
active at the intersection makes the timing one no green may be shown from
(`SignalTiming.no_green`): the controller may cut any phase short.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from datetime import datetime
from enum import StrEnum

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


class SpatTimeSource(StrEnum):
    """Where the hour of a SPaT's TimeMarks comes from."""

    MOY = "moy"  # the SPaT's own MinuteOfTheYear (and DSecond)
    LOCAL_CLOCK = "local_clock"  # the receiver's UTC clock: the SPaT carries no valid minute


@dataclass(frozen=True, slots=True)
class SpatReference:
    """The instant a SPaT's TimeMarks are resolved against, and where it came from."""

    utc: datetime
    source: SpatTimeSource


def spat_reference(
    spat: Spat, intersection_id: int, receiver_utc: datetime
) -> SpatReference | None:
    """The reference instant of the intersection's TimeMarks: its moy + DSecond (falling
    back to the SPAT-level MinuteOfTheYear; the year from the receiver's clock, New Year
    rollover included), else `receiver_utc`, the receiver's clock when the SPaT arrived.
    None when the SPaT has no such intersection."""
    inter = _intersection(spat, intersection_id)
    if inter is None:
        return None
    moy = inter.moy if inter.moy is not None else spat.timestamp_moy
    if moy is not None:
        made = moy_dsecond_to_utc(moy, inter.timestamp_ms, resolve_year(moy, receiver_utc))
        if made is not None:
            return SpatReference(made, SpatTimeSource.MOY)
    return SpatReference(receiver_utc, SpatTimeSource.LOCAL_CLOCK)


TIMING_UNTRUSTED: dict[IntersectionStatus, str] = {
    IntersectionStatus.PREEMPT_IS_ACTIVE: "preemptIsActive",
    IntersectionStatus.SIGNAL_PRIORITY_IS_ACTIVE: "signalPriorityIsActive",
}
"""IntersectionStatusObject bits under which the controller may end any phase early (an
emergency vehicle's preemption, a bus's priority): the timing sent is not the timing served."""

MAX_CONFIDENCE = 15
"""TimeIntervalConfidence is 0..15 (J2735: 0 is 21 %, 15 is 100 %)."""


def timing_untrusted(status: IntersectionStatus) -> str | None:
    """Why no green may be shown from this intersection's timing (None: it may)."""
    named = [name for flag, name in TIMING_UNTRUSTED.items() if status & flag]
    if not named:
        return None
    return f"intersection status {', '.join(named)}: the controller may cut any phase short"


def movement_timing(
    spat: Spat,
    intersection_id: int,
    signal_group: int,
    reference_utc: datetime,
    to_clock_s: Callable[[datetime], float],
    stamp_s: float,
    likely_min_confidence: int = 0,
) -> SignalTiming | None:
    """The signal group's events with end times on the warner's clock, each TimeMark taken in
    the hour nearest `reference_utc` (`spat_reference`), or None when the SPaT has no such
    intersection/group or says SPaT is not valid now. A likelyTime sent with a confidence
    below `likely_min_confidence` (TimeIntervalConfidence, 0..15) is left out; the timing's
    `no_green` says why when preemption or priority is active (`timing_untrusted`)."""
    if not 0 <= likely_min_confidence <= MAX_CONFIDENCE:
        raise ValueError(f"likely_min_confidence {likely_min_confidence} is not in 0..15")
    inter = _intersection(spat, intersection_id)
    if inter is None or inter.status & IntersectionStatus.NO_VALID_SPAT_IS_AVAILABLE_AT_THIS_TIME:
        return None
    state = next((s for s in inter.states if s.signal_group == signal_group), None)
    if state is None:
        return None

    def clock_s(tm: int | None) -> float | None:
        utc = time_mark_to_utc(tm, reference_utc) if tm is not None else None
        return to_clock_s(utc) if utc is not None else None

    def trusted(confidence: int | None) -> bool:
        return confidence is None or confidence >= likely_min_confidence

    events = tuple(
        PhaseEvent(
            phase=PHASE_OF[ev.phase],
            min_end_s=clock_s(ev.min_end),
            max_end_s=clock_s(ev.max_end),
            likely_end_s=clock_s(ev.likely_time) if trusted(ev.confidence) else None,
        )
        for ev in state.events
    )
    return SignalTiming(stamp_s=stamp_s, events=events, no_green=timing_untrusted(inter.status))


def _intersection(spat: Spat, intersection_id: int) -> IntersectionState | None:
    return next((i for i in spat.intersections if i.id == intersection_id), None)
