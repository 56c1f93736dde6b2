"""IEEE 1609.2 time: Time64 (microseconds) and Time32 (seconds) of TAI since 2004-01-01.

1609.2 counts International Atomic Time from 00:00:00 UTC on 1 January 2004, so a Time64
includes every leap second since then. The table below is IERS's list of the leap seconds
inserted after 2004 (none has been announced after 2016).
"""

from __future__ import annotations

from datetime import UTC, datetime, timedelta

EPOCH = datetime(2004, 1, 1, tzinfo=UTC)
LEAP_SECONDS_AFTER_2004 = (
    datetime(2006, 1, 1, tzinfo=UTC),
    datetime(2009, 1, 1, tzinfo=UTC),
    datetime(2012, 7, 1, tzinfo=UTC),
    datetime(2015, 7, 1, tzinfo=UTC),
    datetime(2017, 1, 1, tzinfo=UTC),
)


def _leaps(utc: datetime) -> int:
    return sum(1 for leap in LEAP_SECONDS_AFTER_2004 if utc >= leap)


def time64(utc: datetime) -> int:
    """The Time64 of a UTC instant (whole microseconds)."""
    return (utc - EPOCH) // timedelta(microseconds=1) + _leaps(utc) * 1_000_000


def utc_of_time64(value: int) -> datetime:
    """The UTC instant of a Time64 (the leap-second count taken at that instant)."""
    approx = EPOCH + timedelta(microseconds=value)
    utc = approx - timedelta(seconds=_leaps(approx))
    return approx - timedelta(seconds=_leaps(utc))


def time32(utc: datetime) -> int:
    """The Time32 of a UTC instant (whole seconds, rounded down)."""
    return time64(utc) // 1_000_000


def utc_of_time32(value: int) -> datetime:
    return utc_of_time64(value * 1_000_000)
