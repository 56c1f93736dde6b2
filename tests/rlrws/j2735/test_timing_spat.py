"""SPaT -> SignalTiming for the warner: phase mapping and end times on the warner's clock."""

from __future__ import annotations

from datetime import UTC, datetime, timedelta

import pytest

from rlrws.common.types import Phase
from rlrws.j2735.examples import RIG_INTERSECTION_ID, rig_spat
from rlrws.j2735.messages import (
    IntersectionState,
    IntersectionStatus,
    MovementEvent,
    MovementPhaseState,
    MovementState,
    Spat,
)
from rlrws.j2735.timefields import moy_and_dsecond, time_mark
from rlrws.j2735.timing import PHASE_OF, movement_timing, spat_reference_utc, spat_year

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
    timing = movement_timing(spat, RIG_INTERSECTION_ID, 2, 2026, clock_s, stamp_s=1805.25)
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
    timing = movement_timing(spat, 7, 3, 2026, clock_s, stamp_s=0.0)
    assert timing is not None and time_mark(end) == 30
    assert timing.events[0].min_end_s == pytest.approx(clock_s(end))


def test_unknown_end_times_become_none() -> None:
    now = T0 + timedelta(minutes=3)
    events = [MovementEvent(MovementPhaseState.STOP_AND_REMAIN, min_end=36_001, max_end=36_111)]
    timing = movement_timing(one_group_spat(now, events), 7, 3, 2026, clock_s, 0.0)
    assert timing is not None
    assert timing.events[0].min_end_s is None and timing.events[0].max_end_s is None


def test_missing_intersection_group_or_time_reference_gives_none() -> None:
    now = T0 + timedelta(minutes=3)
    spat = one_group_spat(now, [MovementEvent(MovementPhaseState.DARK)])
    assert movement_timing(spat, 8, 3, 2026, clock_s, 0.0) is None
    assert movement_timing(spat, 7, 4, 2026, clock_s, 0.0) is None
    no_time = Spat(
        [IntersectionState(7, 0, [MovementState(3, [MovementEvent(MovementPhaseState.DARK)])])]
    )
    assert movement_timing(no_time, 7, 3, 2026, clock_s, 0.0) is None


def test_no_valid_spat_flag_gives_none() -> None:
    now = T0 + timedelta(minutes=3)
    flag = IntersectionStatus.NO_VALID_SPAT_IS_AVAILABLE_AT_THIS_TIME
    spat = one_group_spat(now, [MovementEvent(MovementPhaseState.DARK)], status=flag)
    assert movement_timing(spat, 7, 3, 2026, clock_s, 0.0) is None


def test_spat_level_minute_is_the_fallback_reference() -> None:
    state = IntersectionState(7, 0, [], timestamp_ms=30_000)
    assert spat_reference_utc(state, 2026, spat_moy=1) == datetime(2026, 1, 1, 0, 1, 30, tzinfo=UTC)
    assert spat_reference_utc(state, 2026) is None


def test_spat_year_at_new_year() -> None:
    stamped = datetime(2026, 12, 31, 23, 59, 59, tzinfo=UTC)
    spat = rig_spat(stamped)
    assert spat_year(spat, RIG_INTERSECTION_ID, stamped + timedelta(seconds=3)) == 2026
