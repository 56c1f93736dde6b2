"""TimeMark / MinuteOfTheYear / DSecond conversions around hour and year rollover, leap and
unknown values."""

from __future__ import annotations

from datetime import UTC, datetime, timedelta, timezone

import pytest

from rlrws.j2735.timefields import (
    dsecond,
    moy_and_dsecond,
    moy_dsecond_to_utc,
    resolve_year,
    time_mark,
    time_mark_to_utc,
)


def utc(*args: int) -> datetime:
    return datetime(*args, tzinfo=UTC)


def test_moy_and_dsecond_at_year_start_and_end() -> None:
    assert moy_and_dsecond(utc(2026, 1, 1)) == (0, 0)
    # 2026 is a common year: 365 * 1440 minutes, the last one is 525599.
    assert moy_and_dsecond(utc(2026, 12, 31, 23, 59, 59, 999_000)) == (525_599, 59_999)
    # 2028 is a leap year: its last minute is 527039, one below the "invalid" 527040.
    assert moy_and_dsecond(utc(2028, 12, 31, 23, 59, 0)) == (527_039, 0)


@pytest.mark.parametrize(
    "instant",
    [
        utc(2026, 1, 1),
        utc(2026, 12, 31, 23, 59, 59, 999_999),
        datetime(2026, 3, 1, 1, 30, 7, 250_500, tzinfo=timezone(timedelta(hours=2, minutes=30))),
    ],
)
def test_dsecond_is_moy_and_dsecond_s(instant: datetime) -> None:
    assert dsecond(instant) == moy_and_dsecond(instant)[1]


def test_dsecond_refuses_a_naive_datetime() -> None:
    with pytest.raises(ValueError, match="naive"):
        dsecond(datetime(2026, 1, 1))


def test_moy_and_dsecond_converts_other_timezones_to_utc() -> None:
    local = datetime(2026, 3, 1, 1, 30, tzinfo=timezone(timedelta(hours=2)))
    assert moy_and_dsecond(local) == moy_and_dsecond(utc(2026, 2, 28, 23, 30))


def test_naive_datetimes_are_refused() -> None:
    with pytest.raises(ValueError, match="naive"):
        time_mark(datetime(2026, 1, 1))


def test_time_mark_rounds_to_the_nearest_tenth_and_wraps_at_the_hour() -> None:
    assert time_mark(utc(2026, 5, 1, 10, 0, 0)) == 0
    assert time_mark(utc(2026, 5, 1, 10, 59, 59, 900_000)) == 35_999
    assert time_mark(utc(2026, 5, 1, 10, 12, 3, 440_000)) == 7_234
    assert time_mark(utc(2026, 5, 1, 10, 12, 3, 460_000)) == 7_235
    # The hour's last 50 ms round up to the next hour's 0, never to the leap value 36000.
    assert time_mark(utc(2026, 5, 1, 10, 59, 59, 960_000)) == 0


def test_time_mark_in_the_same_hour() -> None:
    ref = utc(2026, 5, 1, 10, 20, 0)
    assert time_mark_to_utc(12_345, ref) == utc(2026, 5, 1, 10, 20, 34, 500_000)


def test_time_mark_rolls_into_the_next_hour() -> None:
    ref = utc(2026, 5, 1, 10, 59, 50)  # the SPaT's own time, ten seconds before the hour
    assert time_mark_to_utc(100, ref) == utc(2026, 5, 1, 11, 0, 10)


def test_time_mark_rolls_back_into_the_previous_hour() -> None:
    ref = utc(2026, 5, 1, 11, 0, 5)  # a start time read just after the hour
    assert time_mark_to_utc(35_950, ref) == utc(2026, 5, 1, 10, 59, 55)


def test_time_mark_rolls_over_the_year() -> None:
    ref = utc(2026, 12, 31, 23, 59, 58)
    assert time_mark_to_utc(30, ref) == utc(2027, 1, 1, 0, 0, 3)


def test_time_mark_window_is_plus_minus_thirty_minutes() -> None:
    ref = utc(2026, 5, 1, 10, 10, 0)
    assert time_mark_to_utc(24_000 - 1, ref) == utc(2026, 5, 1, 10, 39, 59, 900_000)
    assert time_mark_to_utc(24_100, ref) == utc(2026, 5, 1, 9, 40, 10)


def test_leap_second_folds_onto_the_end_of_the_hour() -> None:
    ref = utc(2026, 6, 30, 23, 59, 59)
    assert time_mark_to_utc(36_000, ref) == utc(2026, 7, 1, 0, 0, 0)
    assert time_mark_to_utc(36_005, ref) == utc(2026, 7, 1, 0, 0, 0)


@pytest.mark.parametrize("tm", [36_001, 36_111, 36_010, 36_110, -1, 40_000])
def test_unknown_and_reserved_time_marks_give_none(tm: int) -> None:
    assert time_mark_to_utc(tm, utc(2026, 5, 1, 10, 0, 0)) is None


def test_time_mark_round_trip_over_an_hour_boundary() -> None:
    ref = utc(2026, 5, 1, 10, 59, 0)
    for seconds in range(0, 600, 7):
        t = ref + timedelta(seconds=seconds, milliseconds=300)
        assert time_mark_to_utc(time_mark(t), ref) == t


def test_moy_dsecond_to_utc() -> None:
    assert moy_dsecond_to_utc(525_599, 59_999, 2026) == utc(2026, 12, 31, 23, 59, 59, 999_000)
    assert moy_dsecond_to_utc(0, None, 2027) == utc(2027, 1, 1)
    # A leap second (60000..60999) folds onto the end of its minute.
    assert moy_dsecond_to_utc(10, 60_500, 2026) == utc(2026, 1, 1, 0, 11, 0)
    # DSecond unavailable: the minute is still known.
    assert moy_dsecond_to_utc(10, 65_535, 2026) == utc(2026, 1, 1, 0, 10, 0)


@pytest.mark.parametrize("moy", [527_040, 525_600, None, -1])
def test_invalid_minutes_give_none(moy: int | None) -> None:
    assert moy_dsecond_to_utc(moy, 0, 2026) is None  # 2026 has 525600 minutes


def test_resolve_year_across_new_year() -> None:
    new_year = utc(2027, 1, 1, 0, 0, 2)
    assert resolve_year(525_599, new_year) == 2026  # stamped 31 Dec 23:59, read just after
    assert resolve_year(0, new_year) == 2027
    assert resolve_year(0, utc(2026, 12, 31, 23, 59, 59)) == 2027  # a clock a bit behind
    assert resolve_year(300_000, utc(2026, 7, 1)) == 2026
