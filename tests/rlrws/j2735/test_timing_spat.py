"""SPaT -> SignalTiming for the warner: phase mapping and end times on the warner's clock."""

from __future__ import annotations

import dataclasses
from datetime import UTC, datetime, timedelta

import pytest
from support.j2735_testdata import needs_interop, sample_bytes

from rlrws.common.types import Phase
from rlrws.core.gate import current_event
from rlrws.j2735.codec import decode_frame
from rlrws.j2735.examples import RIG_INTERSECTION_ID, rig_spat
from rlrws.j2735.messages import (
    IntersectionState,
    IntersectionStatus,
    MovementEvent,
    MovementPhaseState,
    MovementState,
    Spat,
)
from rlrws.j2735.timefields import MOY_INVALID, moy_and_dsecond, time_mark
from rlrws.j2735.timing import (
    PHASE_OF,
    SpatReference,
    SpatTimeSource,
    movement_timing,
    spat_reference,
)

T0 = datetime(2026, 12, 14, 21, 0, 0, tzinfo=UTC)


def clock_s(utc: datetime) -> float:
    return (utc - T0).total_seconds()


def one_group_spat(now: datetime, events: list[MovementEvent], **kwargs: object) -> Spat:
    moy, ms = moy_and_dsecond(now)
    state = IntersectionState(7, 0, [MovementState(3, events)], moy=moy, timestamp_ms=ms, **kwargs)
    return Spat([state])


@pytest.mark.parametrize(
    ("phase", "expected"),
    [
        (MovementPhaseState.STOP_AND_REMAIN, Phase.RED),
        (MovementPhaseState.STOP_THEN_PROCEED, Phase.RED),
        (MovementPhaseState.PROTECTED_CLEARANCE, Phase.YELLOW),
        (MovementPhaseState.PERMISSIVE_CLEARANCE, Phase.YELLOW),
        (MovementPhaseState.PROTECTED_MOVEMENT_ALLOWED, Phase.GREEN),
        (MovementPhaseState.PERMISSIVE_MOVEMENT_ALLOWED, Phase.GREEN),
        (MovementPhaseState.PRE_MOVEMENT, Phase.GREEN),
        (MovementPhaseState.DARK, Phase.UNKNOWN),
        (MovementPhaseState.UNAVAILABLE, Phase.UNKNOWN),
    ],
)
def test_phase_mapping(phase: MovementPhaseState, expected: Phase) -> None:
    assert PHASE_OF[phase] is expected


def test_every_phase_state_is_mapped() -> None:
    assert set(PHASE_OF) == set(MovementPhaseState)


def test_rig_spat_timing_on_the_warner_clock() -> None:
    now = T0 + timedelta(minutes=30, seconds=5, milliseconds=250)
    spat = rig_spat(now)
    reference = spat_reference(spat, RIG_INTERSECTION_ID, receiver_utc=now)
    assert reference is not None and reference.source is SpatTimeSource.MOY
    timing = movement_timing(spat, RIG_INTERSECTION_ID, 2, reference.utc, clock_s, 1805.25)
    assert timing is not None
    assert timing.stamp_s == 1805.25
    (event,) = timing.events
    assert event.phase is Phase.GREEN
    # rig_spat ends green 12.0 s after `now`, to the tenth of a second
    assert event.min_end_s == pytest.approx(clock_s(now) + 12.0, abs=0.06)
    assert timing.phase_at(clock_s(now) + 11.0) is Phase.GREEN
    assert timing.phase_at(clock_s(now) + 13.0) is Phase.UNKNOWN


def test_end_time_across_the_hour_comes_from_the_spat_not_the_receiver() -> None:
    now = datetime(2026, 12, 14, 21, 59, 58, tzinfo=UTC)
    end = now + timedelta(seconds=5)  # 22:00:03: TimeMark 30
    events = [MovementEvent(MovementPhaseState.STOP_AND_REMAIN, min_end=time_mark(end))]
    spat = one_group_spat(now, events)
    # a receiver clock 25 min ahead would put TimeMark 30 in 22:00, but the SPaT says 21:59
    reference = spat_reference(spat, 7, receiver_utc=now + timedelta(minutes=25))
    assert reference == SpatReference(now, SpatTimeSource.MOY)
    timing = movement_timing(spat, 7, 3, reference.utc, clock_s, stamp_s=0.0)
    assert timing is not None and time_mark(end) == 30
    assert timing.events[0].min_end_s == pytest.approx(clock_s(end))


def no_moy_spat(min_end: int) -> Spat:
    """A SPaT as CDOT's default sender makes it: TimeMarks, no MinuteOfTheYear."""
    event = MovementEvent(MovementPhaseState.STOP_AND_REMAIN, min_end=min_end, max_end=min_end)
    return Spat([IntersectionState(7, 0, [MovementState(3, [event])], timestamp_ms=58_000)])


@pytest.mark.parametrize(
    ("received", "min_end", "expected"),
    [
        # in the receiver's hour
        (datetime(2026, 12, 14, 21, 20, 0, tzinfo=UTC), 12_345, (21, 20, 34.5)),
        # just past the hour rollover: TimeMark 30 received at 21:59:58 is 22:00:03
        (datetime(2026, 12, 14, 21, 59, 58, tzinfo=UTC), 30, (22, 0, 3.0)),
        # received just after the hour, a TimeMark of the hour before
        (datetime(2026, 12, 14, 22, 0, 1, tzinfo=UTC), 35_950, (21, 59, 55.0)),
    ],
)
def test_spat_without_moy_is_resolved_against_the_local_clock_hour(
    received: datetime, min_end: int, expected: tuple[int, int, float]
) -> None:
    spat = no_moy_spat(min_end)
    reference = spat_reference(spat, 7, receiver_utc=received)
    assert reference == SpatReference(received, SpatTimeSource.LOCAL_CLOCK)
    timing = movement_timing(spat, 7, 3, reference.utc, clock_s, stamp_s=0.0)
    assert timing is not None
    hour, minute, second = expected
    end = datetime(2026, 12, 14, hour, minute, tzinfo=UTC) + timedelta(seconds=second)
    assert timing.events[0].min_end_s == pytest.approx(clock_s(end))
    assert timing.events[0].max_end_s == pytest.approx(clock_s(end))


def test_an_invalid_minute_of_the_year_falls_back_to_the_local_clock() -> None:
    spat = dataclasses.replace(no_moy_spat(100), timestamp_moy=MOY_INVALID)
    received = datetime(2026, 12, 14, 21, 0, 5, tzinfo=UTC)
    assert spat_reference(spat, 7, received) == SpatReference(received, SpatTimeSource.LOCAL_CLOCK)


def test_unknown_end_times_become_none() -> None:
    now = T0 + timedelta(minutes=3)
    events = [MovementEvent(MovementPhaseState.STOP_AND_REMAIN, min_end=36_001, max_end=36_111)]
    timing = movement_timing(one_group_spat(now, events), 7, 3, now, clock_s, 0.0)
    assert timing is not None
    assert timing.events[0].min_end_s is None and timing.events[0].max_end_s is None


def test_missing_intersection_or_group_gives_none() -> None:
    now = T0 + timedelta(minutes=3)
    spat = one_group_spat(now, [MovementEvent(MovementPhaseState.DARK)])
    assert spat_reference(spat, 8, now) is None
    assert movement_timing(spat, 8, 3, now, clock_s, 0.0) is None
    assert movement_timing(spat, 7, 4, now, clock_s, 0.0) is None


def test_no_valid_spat_flag_gives_none() -> None:
    now = T0 + timedelta(minutes=3)
    flag = IntersectionStatus.NO_VALID_SPAT_IS_AVAILABLE_AT_THIS_TIME
    spat = one_group_spat(now, [MovementEvent(MovementPhaseState.DARK)], status=flag)
    assert movement_timing(spat, 7, 3, now, clock_s, 0.0) is None


def test_spat_level_minute_is_the_fallback_reference() -> None:
    state = IntersectionState(7, 0, [], timestamp_ms=30_000)
    received = datetime(2026, 1, 1, 0, 1, 40, tzinfo=UTC)
    reference = spat_reference(Spat([state], timestamp_moy=1), 7, received)
    assert reference == SpatReference(
        datetime(2026, 1, 1, 0, 1, 30, tzinfo=UTC), SpatTimeSource.MOY
    )


def test_the_minute_keeps_its_year_at_new_year() -> None:
    stamped = datetime(2026, 12, 31, 23, 59, 59, tzinfo=UTC)
    reference = spat_reference(
        rig_spat(stamped), RIG_INTERSECTION_ID, stamped + timedelta(seconds=3)
    )
    assert reference == SpatReference(stamped, SpatTimeSource.MOY)


@needs_interop
@pytest.mark.parametrize(
    ("name", "intersection_id", "green_min_end_s"),
    [("SPAT_17", 12111, 2212.0), ("SPAT_18", 8804, 1802.4)],  # group 2's minEndTime / 10
)
def test_shared_spats_without_moy_are_timed_by_the_local_clock(
    name: str, intersection_id: int, green_min_end_s: float
) -> None:
    spat = decode_frame(sample_bytes(name))
    assert isinstance(spat, Spat) and spat.timestamp_moy is None
    assert spat.intersections[0].moy is None
    received = datetime(2026, 12, 14, 21, 30, 0, tzinfo=UTC)
    reference = spat_reference(spat, intersection_id, received)
    assert reference == SpatReference(received, SpatTimeSource.LOCAL_CLOCK)
    timing = movement_timing(spat, intersection_id, 2, reference.utc, clock_s, 0.0)
    assert timing is not None and timing.events[0].phase is Phase.GREEN
    end = datetime(2026, 12, 14, 21, tzinfo=UTC) + timedelta(seconds=green_min_end_s)
    assert timing.events[0].min_end_s == pytest.approx(clock_s(end))


@pytest.mark.parametrize("min_before_stamp_s", [0.0, 0.3])
def test_a_red_whose_min_end_is_reached_and_no_max_has_an_unknown_end(
    min_before_stamp_s: float,
) -> None:
    """As several deployments send it: minEndTime at (or just before) the SPaT's own stamp,
    no maxEndTime. The red is the current phase and lasts: no end, not one in the past."""
    now = T0 + timedelta(minutes=10)
    tm = time_mark(now - timedelta(seconds=min_before_stamp_s))
    spat = one_group_spat(now, [MovementEvent(MovementPhaseState.STOP_AND_REMAIN, min_end=tm)])
    timing = movement_timing(spat, 7, 3, now, clock_s, clock_s(now))
    assert timing is not None
    (red,) = timing.events
    assert red.end_s() is None
    assert current_event(timing, clock_s(now) + 60.0) is red
    assert timing.phase_at(clock_s(now) + 60.0) is Phase.RED


def test_a_go_phase_ends_at_its_earliest_a_red_at_its_latest() -> None:
    """Without a likely time each phase ends on its safe side: a green at minEndTime (it may
    end then), a red at maxEndTime (it may last until then)."""
    now = T0 + timedelta(minutes=10)
    lo, hi = time_mark(now + timedelta(seconds=4)), time_mark(now + timedelta(seconds=9))
    for state, expected_s in (
        (MovementPhaseState.PROTECTED_MOVEMENT_ALLOWED, 4.0),
        (MovementPhaseState.PROTECTED_CLEARANCE, 4.0),
        (MovementPhaseState.STOP_AND_REMAIN, 9.0),
    ):
        spat = one_group_spat(now, [MovementEvent(state, min_end=lo, max_end=hi)])
        timing = movement_timing(spat, 7, 3, now, clock_s, clock_s(now))
        assert timing is not None
        assert timing.events[0].end_s() == pytest.approx(clock_s(now) + expected_s), state


@pytest.mark.parametrize(
    ("confidence", "kept"), [(None, True), (13, True), (15, True), (12, False)]
)
def test_a_likely_time_is_used_only_with_enough_confidence(
    confidence: int | None, kept: bool
) -> None:
    now = T0 + timedelta(minutes=10)
    lo, likely, hi = (time_mark(now + timedelta(seconds=s)) for s in (2, 6, 20))
    event = MovementEvent(
        MovementPhaseState.STOP_AND_REMAIN,
        min_end=lo,
        max_end=hi,
        likely_time=likely,
        confidence=confidence,
    )
    spat = one_group_spat(now, [event])
    timing = movement_timing(spat, 7, 3, now, clock_s, clock_s(now), likely_min_confidence=13)
    assert timing is not None
    expected_s = 6.0 if kept else 20.0  # not trusted: the red's latest end
    assert timing.events[0].end_s() == pytest.approx(clock_s(now) + expected_s)


def test_a_confidence_setting_outside_the_standards_range_is_refused() -> None:
    now = T0 + timedelta(minutes=10)
    spat = one_group_spat(now, [MovementEvent(MovementPhaseState.STOP_AND_REMAIN, min_end=1)])
    with pytest.raises(ValueError, match="likely_min_confidence 16"):
        movement_timing(spat, 7, 3, now, clock_s, 0.0, likely_min_confidence=16)


@pytest.mark.parametrize(
    ("status", "named"),
    [
        (IntersectionStatus.PREEMPT_IS_ACTIVE, "preemptIsActive"),
        (IntersectionStatus.SIGNAL_PRIORITY_IS_ACTIVE, "signalPriorityIsActive"),
        (IntersectionStatus.FIXED_TIME_OPERATION, None),
    ],
)
def test_preemption_or_priority_means_no_green_from_this_timing(
    status: IntersectionStatus, named: str | None
) -> None:
    now = T0 + timedelta(minutes=10)
    tm = time_mark(now + timedelta(seconds=8))
    event = MovementEvent(
        MovementPhaseState.PROTECTED_MOVEMENT_ALLOWED, min_end=tm, max_end=tm, likely_time=tm
    )
    spat = one_group_spat(now, [event], status=status)
    timing = movement_timing(spat, 7, 3, now, clock_s, clock_s(now))
    assert timing is not None
    if named is None:
        assert timing.no_green is None
    else:
        assert timing.no_green is not None and named in timing.no_green
