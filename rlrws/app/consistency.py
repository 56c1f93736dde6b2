"""SPaT that decodes and is plausible on its own but disagrees with the clock or the MAP.

These are the defects deployed SPaT applications meet (jpo-conflictmonitor's event types):
a SPaT whose own timestamp is far from when it arrived (a frozen or stale SPaT, an RSU clock
offset), a SPaT and a MAP of different intersections or of different signal groups
(intersection reference and signal group alignment), a movement without timing (SPaT minimum
data), end times that contradict each other (minEndTime after maxEndTime), a controller
that says it is not controlling the intersection normally (IntersectionStatusObject). Each
check says why the SPaT cannot be trusted now (None: it can), and the shell warns
`degraded`, uncoloured, for as long as it holds; the first consistent SPaT clears it.
"""

from __future__ import annotations

from datetime import datetime

from rlrws.common.types import SignalTiming
from rlrws.core.gate import current_event
from rlrws.j2735 import IntersectionState, IntersectionStatus, MapData, Spat
from rlrws.j2735.timefields import moy_dsecond_to_utc, resolve_year, time_mark_to_utc

CONTROLLER_NOT_NORMAL: dict[IntersectionStatus, str] = {
    IntersectionStatus.MANUAL_CONTROL_IS_ENABLED: "manualControlIsEnabled",
    IntersectionStatus.STOP_TIME_IS_ACTIVATED: "stopTimeIsActivated",
    IntersectionStatus.FAILURE_FLASH: "failureFlash",
    IntersectionStatus.FAILURE_MODE: "failureMode",
    IntersectionStatus.OFF: "off",
}
"""IntersectionStatusObject bits under which the signals do not follow the timing sent: an
officer's manual control, the controller's stop time (phases held), a failure flash or
another failure, a controller not in operation. Preemption and priority are not among them:
the signals still run, only earlier than sent (`rlrws.j2735.timing.timing_untrusted`)."""


def intersection_stamp(
    spat: Spat, inter: IntersectionState, arrived_utc: datetime
) -> datetime | None:
    """One intersection's own time (its moy + DSecond, else the SPAT-level minute; the year
    of the receiver's clock at arrival); None if it carries no time of its own."""
    moy = inter.moy if inter.moy is not None else spat.timestamp_moy
    if moy is None:
        return None
    return moy_dsecond_to_utc(moy, inter.timestamp_ms, resolve_year(moy, arrived_utc))


def intersection_offset_s(
    spat: Spat, inter: IntersectionState, arrived_utc: datetime
) -> float | None:
    """How far one intersection's own time is behind the SPaT's arrival, in seconds
    (negative: ahead of the receiver's clock); None if it carries no time of its own."""
    made = intersection_stamp(spat, inter, arrived_utc)
    return None if made is None else (arrived_utc - made).total_seconds()


def stamp_offset_s(spat: Spat, arrived_utc: datetime) -> float | None:
    """`intersection_offset_s`, the largest over the SPaT's intersections; None if none
    carries a time of its own."""
    offsets = [
        o
        for inter in spat.intersections
        if (o := intersection_offset_s(spat, inter, arrived_utc)) is not None
    ]
    return max(offsets, key=abs) if offsets else None


def clock_disagreement(
    offset_s: float | None, tolerance_s: float, lag_bound_s: float
) -> str | None:
    """Why a SPaT stamped `offset_s` before its arrival cannot be current (None: no more than
    `lag_bound_s` behind nor `tolerance_s` ahead, or no stamp to compare). A lag within the
    bound may be a deployment's (`rlrws.app.spat_timing` makes the timing conservative by
    it; `stale_stamp` catches a SPaT later than its intersection's usual lag)."""
    if offset_s is None or -tolerance_s <= offset_s <= lag_bound_s:
        return None
    if offset_s > 0:
        return (
            f"spat timestamp {offset_s:.1f} s old on arrival, beyond the {lag_bound_s:g} s lag "
            "bound (frozen, stale or RSU clock behind)"
        )
    return f"spat timestamp {-offset_s:.1f} s ahead of this clock (RSU clock ahead)"


def stale_stamp(age_s: float | None, usual_lag_s: float | None, max_age_s: float) -> str | None:
    """Why a SPaT whose stamp is `age_s` old now cannot be current although its arrivals are
    (a frozen SPaT repeated, a sender that stopped updating its timing): its age beyond the
    intersection's usual lag (`usual_lag_s`, its running arrival lag) exceeds `max_age_s`, the
    age an arrival may have. None: it does not, or there is no stamp or no usual lag. A
    usual lag below 0 (stamps ahead of this clock) counts as none: it excuses no age."""
    if age_s is None or usual_lag_s is None:
        return None
    usual_lag_s = max(usual_lag_s, 0.0)
    if age_s - usual_lag_s <= max_age_s:
        return None
    return (
        f"spat timestamp {age_s:.1f} s old, {age_s - usual_lag_s:.1f} s beyond this "
        f"intersection's usual {usual_lag_s:.2f} s lag (frozen or stale)"
    )


def controller_not_normal(spat: Spat) -> str | None:
    """Why the SPaT's signals do not follow its timing: the `CONTROLLER_NOT_NORMAL` bits its
    intersections' status sets, named (None: none set)."""
    for inter in spat.intersections:
        named = [name for flag, name in CONTROLLER_NOT_NORMAL.items() if inter.status & flag]
        if named:
            return f"intersection {inter.id} status {', '.join(named)}: signals not as timed"
    return None


def end_times_contradict(spat: Spat, reference_utc: datetime) -> str | None:
    """Why the SPaT's timing cannot be right: a phase whose minEndTime (earliest end) is after
    its maxEndTime (latest end), each TimeMark taken in the hour nearest `reference_utc`
    (the SPaT's own time, `rlrws.j2735.timing.spat_reference`). None: none is."""
    for inter in spat.intersections:
        for state in inter.states:
            for event in state.events:
                if event.min_end is None or event.max_end is None:
                    continue
                min_utc = time_mark_to_utc(event.min_end, reference_utc)
                max_utc = time_mark_to_utc(event.max_end, reference_utc)
                if min_utc is not None and max_utc is not None and min_utc > max_utc:
                    return (
                        f"spat of intersection {inter.id} signal group {state.signal_group}: "
                        f"minEndTime {_hms(min_utc)} after maxEndTime {_hms(max_utc)} "
                        f"({event.phase})"
                    )
    return None


def _hms(utc: datetime) -> str:
    """An instant as the SPaT's tenths of a second show it: 12:00:03.4."""
    return f"{utc:%H:%M:%S}.{utc.microsecond // 100_000}"


def map_mismatch(spat: Spat, map_data: MapData) -> str | None:
    """Why the SPaT does not go with the MAP: no intersection in common, or signal groups
    of the MAP's lanes that the SPaT of that intersection does not carry (never group 0,
    J2735's "not available": no SPaT carries it)."""
    spat_ids = {i.id for i in spat.intersections}
    map_ids = {i.id for i in map_data.intersections}
    common = spat_ids & map_ids
    if not common:
        return f"spat for intersection {sorted(spat_ids)}, map for {sorted(map_ids)}"
    for inter in spat.intersections:
        if inter.id not in common:
            continue
        geometry = map_data.intersection(inter.id)
        assert geometry is not None
        used = {
            c.governing_group
            for lane in geometry.lanes
            for c in lane.connections
            if c.governing_group is not None
        }
        missing = used - {s.signal_group for s in inter.states}
        if missing:
            return (
                f"spat of intersection {inter.id} lacks signal groups {sorted(missing)} of its map"
            )
    return None


def timing_missing(
    timing: SignalTiming | None, signal_group: int | None, now_s: float
) -> str | None:
    """Why the ego's movement has no usable timing: its current phase carries no end time
    at all (None: it has one, or there is no movement to judge). A phase whose end is
    unknown although it carries times (a red with a minEndTime and no maxEndTime) is not
    missing timing: the core decides on it (a red that lasts)."""
    if timing is None or not timing.events:
        return None
    current = current_event(timing, now_s)
    if current is not None and not current.carries_time():
        return f"spat timing missing for signal group {signal_group}"
    return None
