"""How SPaT timing is read (`rlrws.app.spat_timing`): the running arrival lag and the timing
made conservative by a lag beyond the nominal one."""

from __future__ import annotations

from datetime import UTC, datetime, timedelta

import pytest
from pydantic import ValidationError

from rlrws.app.settings import WarnerAppSettings
from rlrws.app.spat_timing import ArrivalLag, SpatTimingSettings, made_conservative
from rlrws.common.types import Phase, PhaseEvent, SignalTiming
from rlrws.j2735 import IntersectionRef

T0 = datetime(2026, 6, 1, 12, tzinfo=UTC)
A, B, C = IntersectionRef(None, 1), IntersectionRef(None, 2), IntersectionRef(None, 3)


def _heard(lags: ArrivalLag, ref: IntersectionRef, stamp_s: float, lag_s: float) -> None:
    stamp = T0 + timedelta(seconds=stamp_s)
    lags.heard(ref, stamp, stamp + timedelta(seconds=lag_s))


def test_the_running_lag_is_the_median_of_the_recent_new_stamps() -> None:
    lags = ArrivalLag(SpatTimingSettings(lag_window=5), max_intersections=8)
    assert lags.lag_s(A) is None
    for k, lag_s in enumerate([0.6, 0.65, 3.0, 0.7, 0.62]):  # one SPaT very late
        _heard(lags, A, 0.1 * k, lag_s)
    assert lags.lag_s(A) == pytest.approx(0.65)
    for k in range(5, 10):  # the window moves on
        _heard(lags, A, 0.1 * k, 0.2)
    assert lags.lag_s(A) == pytest.approx(0.2)
    assert lags.lag_s(B) is None and lags.lag_s(None) is None


def test_a_repeated_stamp_measures_nothing() -> None:
    """A frozen SPaT repeated (the same stamp, arriving ever later) does not move the lag: it
    stays the intersection's usual one, against which the frozen SPaT shows as stale."""
    lags = ArrivalLag(SpatTimingSettings(lag_window=5), max_intersections=8)
    _heard(lags, A, 0.0, 0.15)
    for k in range(1, 20):
        _heard(lags, A, 0.0, 0.15 + 0.1 * k)
    assert lags.lag_s(A) == pytest.approx(0.15)
    lags.heard(A, None, T0)  # no stamp: nothing to measure
    assert lags.lag_s(A) == pytest.approx(0.15)


def test_at_most_max_intersections_are_tracked_the_longest_unheard_goes() -> None:
    lags = ArrivalLag(SpatTimingSettings(), max_intersections=2)
    _heard(lags, A, 0.0, 0.1)
    _heard(lags, B, 0.0, 0.2)
    _heard(lags, A, 0.1, 0.1)  # A heard again: B is the longest unheard
    _heard(lags, C, 0.0, 0.3)
    assert (lags.lag_s(A), lags.lag_s(B), lags.lag_s(C)) == (0.1, None, 0.3)


TIMING = SignalTiming(
    0.0,
    (
        PhaseEvent(Phase.GREEN, min_end_s=4.0, max_end_s=6.0, likely_end_s=5.0),
        PhaseEvent(Phase.YELLOW, min_end_s=9.0),
        PhaseEvent(Phase.RED, min_end_s=30.0, max_end_s=40.0),
        PhaseEvent(Phase.UNKNOWN, likely_end_s=50.0),
    ),
)


def test_a_lag_beyond_the_allowance_ends_go_phases_earlier_and_reds_later() -> None:
    out = made_conservative(TIMING, lag_s=0.7, allowance_s=0.5)
    green, yellow, red, unknown = out.events
    assert (green.min_end_s, green.max_end_s, green.likely_end_s) == pytest.approx((3.8, 5.8, 4.8))
    assert (yellow.min_end_s, yellow.max_end_s) == (pytest.approx(8.8), None)
    assert (red.min_end_s, red.max_end_s) == pytest.approx((30.2, 40.2))
    assert unknown == TIMING.events[3]
    assert out.caveat is not None and "0.70 s late" in out.caveat and "0.20 s" in out.caveat
    assert out.stamp_s == TIMING.stamp_s


@pytest.mark.parametrize("lag_s", [None, 0.15, 0.5, -0.3])
def test_a_lag_within_the_allowance_leaves_the_timing_as_sent(lag_s: float | None) -> None:
    assert made_conservative(TIMING, lag_s=lag_s, allowance_s=0.5) is TIMING


def test_a_caveat_already_there_is_kept() -> None:
    timing = SignalTiming(0.0, TIMING.events, caveat="something else")
    out = made_conservative(timing, lag_s=0.9, allowance_s=0.5)
    assert out.caveat is not None and out.caveat.startswith("something else; spat 0.90 s late")


def test_the_lag_bound_may_not_be_below_the_nominal_lag() -> None:
    node = {"name": "rlrws-warner"}
    settings = WarnerAppSettings.model_validate({"node": node, "spat_timing": {"lag_bound_s": 1.2}})
    assert settings.spat_timing.lag_bound_s == 1.2
    with pytest.raises(ValidationError, match="lag_bound_s 0.3 is below"):
        WarnerAppSettings.model_validate({"node": node, "spat_timing": {"lag_bound_s": 0.3}})
    with pytest.raises(ValidationError, match="likely_min_confidence"):
        SpatTimingSettings(likely_min_confidence=16)
