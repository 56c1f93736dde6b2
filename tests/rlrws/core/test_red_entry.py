"""When a trajectory reaches the bar and whether the light is certainly red then
(`rlrws.core.red_entry`), on hand-made timings."""

import math

import pytest

from rlrws.common.types import Phase, PhaseEvent, SignalTiming
from rlrws.core.red_entry import accel_crossing_s, go_windows, plan_crossing_s, red_entry

G, Y, R = Phase.GREEN, Phase.YELLOW, Phase.RED
GREEN_THEN_RED = SignalTiming(0.0, (PhaseEvent(G, 4.0, 4.0), PhaseEvent(R, 30.0, 30.0)))
ACTUATED = SignalTiming(
    0.0,
    (
        PhaseEvent(G, min_end_s=4.0, max_end_s=9.0, likely_end_s=6.0),
        PhaseEvent(Y, min_end_s=7.0, max_end_s=12.0),
        PhaseEvent(R, min_end_s=40.0, max_end_s=50.0),
    ),
)


def test_the_windows_run_from_the_earliest_start_to_the_latest_end() -> None:
    assert go_windows(ACTUATED, 0.0) == [(-math.inf, 9.0), (4.0, 12.0), (40.0, math.inf)]
    # past the green's likely end the yellow is current (as the gate finds it): it is on now
    assert go_windows(ACTUATED, 6.5) == [(-math.inf, 12.0), (40.0, math.inf)]


def test_a_green_without_a_successor_ends_in_a_red_that_lasts() -> None:
    timing = SignalTiming(0.0, (PhaseEvent(G, 4.0),))
    assert go_windows(timing, 0.0) == [(-math.inf, 4.0)]
    assert red_entry(timing, 0.0, 5.6) == 4.0
    assert red_entry(timing, 0.0, 100.0) == 4.0


@pytest.mark.parametrize(
    ("crossing_s", "go_end_s"),
    [
        (3.0, None),  # in the green
        (5.6, 4.0),  # 1.6 s into the red (the field case)
        (29.9, 4.0),
        (30.0, None),  # the red's earliest end: the green may be back
    ],
)
def test_a_crossing_is_on_red_outside_every_window(
    crossing_s: float, go_end_s: float | None
) -> None:
    assert red_entry(GREEN_THEN_RED, 0.0, crossing_s) == go_end_s


def test_a_crossing_in_the_yellow_is_legal_after_its_latest_end_it_is_not() -> None:
    assert red_entry(ACTUATED, 0.0, 11.0) is None  # the yellow may last to 12 s
    assert red_entry(ACTUATED, 0.0, 12.5) == 12.0


def test_under_a_red_only_its_earliest_end_lets_a_crossing_through() -> None:
    red = SignalTiming(0.0, (PhaseEvent(R, min_end_s=20.0, max_end_s=25.0), PhaseEvent(G)))
    assert red_entry(red, 0.0, 5.0) == -math.inf  # red now, no permissive phase before
    assert red_entry(red, 0.0, 21.0) is None
    unknown_end = SignalTiming(0.0, (PhaseEvent(R),))
    assert go_windows(unknown_end, 0.0) == []
    assert red_entry(unknown_end, 0.0, 1e6) == -math.inf


def test_a_plan_crossing_is_interpolated_and_none_past_its_horizon() -> None:
    t = (0.0, 1.0, 2.0, 3.0)
    assert plan_crossing_s(t, (-25.0, -15.0, -5.0, 5.0)) == pytest.approx(2.5)
    assert plan_crossing_s(t, (-25.0, -20.0, -16.0, -13.0)) is None


def test_the_ego_at_its_advised_acceleration() -> None:
    assert accel_crossing_s(1.0, -87.0, 13.0, 0.0) == pytest.approx(1.0 + 87.0 / 13.0)
    assert accel_crossing_s(0.0, -50.0, 0.0, 1.0) == pytest.approx(10.0)  # 50 = t^2 / 2
    assert accel_crossing_s(0.0, -50.0, 10.0, -2.0) is None  # stops after 25 m
    assert accel_crossing_s(0.0, -50.0, 0.0, 0.0) is None
