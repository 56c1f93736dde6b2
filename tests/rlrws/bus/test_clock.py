from __future__ import annotations

import time
from datetime import UTC, datetime, timedelta, timezone

import pytest

from rlrws.bus.clock import SimClock, Timer, WallClock


def test_wall_clock_shares_the_run_epoch() -> None:
    epoch = time.time() - 100.0
    clock = WallClock(datetime(2026, 12, 31, 23, 59, tzinfo=UTC), epoch_unix_s=epoch)
    assert 100.0 <= clock.now_s() < 110.0
    assert clock.utc_at(60.0) == datetime(2027, 1, 1, tzinfo=UTC)
    assert clock.wall_unix_at(5.0) == epoch + 5.0


def test_field_wall_clock_is_unix_time() -> None:
    clock = WallClock()
    assert abs(clock.now_s() - time.time()) < 1.0
    assert clock.utc_at(0.0) == datetime(1970, 1, 1, tzinfo=UTC)


def test_sim_clock_only_moves_forward() -> None:
    clock = SimClock(datetime(2026, 6, 1, tzinfo=UTC))
    clock.advance_to(0.15)
    assert clock.now_s() == 0.15
    assert clock.utc_at(0.15) == datetime(2026, 6, 1, tzinfo=UTC) + timedelta(seconds=0.15)
    with pytest.raises(ValueError, match="cannot go back"):
        clock.advance_to(0.1)


def test_clock_needs_utc() -> None:
    with pytest.raises(ValueError, match="UTC"):
        SimClock(datetime(2026, 6, 1))
    with pytest.raises(ValueError, match="UTC"):
        WallClock(datetime(2026, 6, 1, tzinfo=timezone(timedelta(hours=2))))


def test_timer_ticks_are_multiples_without_drift() -> None:
    timer = Timer(0.1, lambda _t: None, phase_s=0.05)
    timer.start_at(0.0)
    ticks = []
    for _ in range(1000):
        ticks.append(timer.due_s)
        timer.fired()
    assert ticks[0] == 0.05
    assert ticks[999] == 0.05 + 999 * 0.1
    timer.start_at(0.25)
    assert timer.due_s == pytest.approx(0.25)
    timer.start_at(0.2500001)
    assert timer.due_s == pytest.approx(0.35)


def test_timer_rejects_bad_period() -> None:
    with pytest.raises(ValueError, match="period_s"):
        Timer(0.0, lambda _t: None)
