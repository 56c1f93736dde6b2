"""SPaT content the shell refuses (`rlrws.app.consistency`): J2735 semantics of the status,
the end times, the signal groups and the time stamp."""

from __future__ import annotations

from datetime import UTC, datetime, timedelta

import pytest

from rlrws.app.consistency import (
    clock_disagreement,
    controller_not_normal,
    end_times_contradict,
    map_mismatch,
    stale_stamp,
    timing_missing,
)
from rlrws.common.types import Phase, PhaseEvent, SignalTiming
from rlrws.j2735 import (
    IntersectionState,
    IntersectionStatus,
    MovementEvent,
    MovementPhaseState,
    MovementState,
    Spat,
)
from rlrws.j2735.geometry import LaneSpec, build_intersection_map
from rlrws.j2735.timefields import time_mark

NOW = datetime(2026, 6, 1, 12, 30, tzinfo=UTC)
NO_STATUS = IntersectionStatus(0)


def _spat(events: list[MovementEvent], status: IntersectionStatus = NO_STATUS) -> Spat:
    return Spat([IntersectionState(9, 0, [MovementState(4, events)], status=status)])


def _tm(s: float) -> int:
    return time_mark(NOW + timedelta(seconds=s))


@pytest.mark.parametrize(
    ("status", "named"),
    [
        (IntersectionStatus.FAILURE_FLASH, "failureFlash"),
        (IntersectionStatus.MANUAL_CONTROL_IS_ENABLED, "manualControlIsEnabled"),
        (IntersectionStatus.STOP_TIME_IS_ACTIVATED, "stopTimeIsActivated"),
        (IntersectionStatus.OFF, "off"),
        (IntersectionStatus.FAILURE_MODE, "failureMode"),
    ],
)
def test_a_controller_not_running_normally_is_named(status: IntersectionStatus, named: str) -> None:
    why = controller_not_normal(_spat([], status | IntersectionStatus.FIXED_TIME_OPERATION))
    assert why is not None and named in why and "intersection 9" in why


@pytest.mark.parametrize(
    "status",
    [
        IntersectionStatus(0),
        IntersectionStatus.FIXED_TIME_OPERATION,
        IntersectionStatus.PREEMPT_IS_ACTIVE,  # the signals run, earlier: no_green, not here
        IntersectionStatus.RECENT_MAP_MESSAGE_UPDATE,
    ],
)
def test_a_normally_running_controller_passes(status: IntersectionStatus) -> None:
    assert controller_not_normal(_spat([], status)) is None


def test_min_end_after_max_end_is_refused_with_the_group_and_both_times() -> None:
    bad = MovementEvent(MovementPhaseState.PROTECTED_CLEARANCE, min_end=_tm(8.0), max_end=_tm(3.0))
    why = end_times_contradict(_spat([bad]), NOW)
    assert why is not None
    assert "signal group 4" in why and "12:30:08.0" in why and "12:30:03.0" in why


def test_end_times_in_order_or_without_a_max_pass() -> None:
    ok = MovementEvent(MovementPhaseState.STOP_AND_REMAIN, min_end=_tm(3.0), max_end=_tm(3.0))
    no_max = MovementEvent(MovementPhaseState.STOP_AND_REMAIN, min_end=_tm(3.0))
    assert end_times_contradict(_spat([ok, no_max]), NOW) is None


def test_min_and_max_across_the_top_of_the_hour_are_in_order() -> None:
    at = NOW.replace(minute=59, second=58)
    event = MovementEvent(
        MovementPhaseState.STOP_AND_REMAIN,
        min_end=time_mark(at + timedelta(seconds=1)),
        max_end=time_mark(at + timedelta(seconds=5)),  # TimeMark 30 of the next hour
    )
    assert end_times_contradict(_spat([event]), at) is None


def test_signal_group_0_of_the_map_is_never_required_of_the_spat() -> None:
    lanes = [
        LaneSpec(
            lane_id=1,
            ingress=True,
            approach_id=1,
            nodes_latlon=[(44.7473, -93.3988), (44.7430, -93.3988)],
            connects_to=[(15, 4), (16, 0)],  # 0: J2735 "not available"
        )
    ]
    map_data = build_intersection_map(9, 44.7474, -93.3988, lanes)
    other_group = Spat([IntersectionState(9, 0, [MovementState(5, [])])])
    why = map_mismatch(other_group, map_data)
    assert why is not None and "[4]" in why  # group 4 is missing, 0 is not asked for
    spat = _spat([MovementEvent(MovementPhaseState.STOP_AND_REMAIN, min_end=_tm(3.0))])
    assert map_mismatch(spat, map_data) is None


@pytest.mark.parametrize(
    ("offset_s", "refused"),
    [(0.65, None), (1.0, None), (1.2, "lag bound"), (-0.4, None), (-0.6, "ahead"), (None, None)],
)
def test_a_spat_is_refused_beyond_the_lag_bound_or_ahead_beyond_the_tolerance(
    offset_s: float | None, refused: str | None
) -> None:
    why = clock_disagreement(offset_s, tolerance_s=0.5, lag_bound_s=1.0)
    assert (why is None) if refused is None else (why is not None and refused in why)


@pytest.mark.parametrize(
    ("age_s", "usual_s", "stale"),
    [
        (0.7, 0.65, False),  # a deployment's lag, the SPaT just in
        (1.1, 0.65, False),  # 0.45 s beyond its usual lag
        (0.8, 0.15, True),  # a frozen SPaT on a link of 0.15 s
        (0.6, -2.0, True),  # stamps ahead excuse no age
        (0.6, None, False),
        (None, 0.1, False),
    ],
)
def test_a_stamp_older_than_its_usual_lag_allows_is_stale(
    age_s: float | None, usual_s: float | None, stale: bool
) -> None:
    why = stale_stamp(age_s, usual_s, max_age_s=0.5)
    assert (why is not None) is stale
    if stale:
        assert "frozen or stale" in why


def test_a_phase_with_times_but_an_unknown_end_is_not_missing_timing() -> None:
    lasting = SignalTiming(0.0, (PhaseEvent(Phase.RED, min_end_s=0.0),))
    assert timing_missing(lasting, 4, now_s=10.0) is None
    bare = SignalTiming(0.0, (PhaseEvent(Phase.RED),))
    assert timing_missing(bare, 4, now_s=10.0) == "spat timing missing for signal group 4"
