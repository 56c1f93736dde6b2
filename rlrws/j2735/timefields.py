"""J2735 time fields <-> UTC datetimes.

- MinuteOfTheYear (moy): minutes since 1 January 00:00 UTC; 527040 = invalid. It carries no
  year: the year comes from the receiver's clock date, and only the year
  (`resolve_year` picks last, this or next year, whichever puts the minute nearest the
  receiver's clock, so a SPaT stamped 31 Dec 23:59 and read at 1 Jan 00:00:02 keeps its year).
- DSecond: milliseconds in the minute; 60000..60999 is a leap second, 65535 unavailable.
- TimeMark: tenths of a second in the hour (0..35999). The hour is NOT on the wire: it is
  resolved from a reference instant, the message's own moy/DSecond where it carries them,
  else the receiver's clock (`rlrws.j2735.timing.spat_reference`), taking the hour that puts
  the instant within +-30 minutes of the reference.
  36000 is the leap second (2020 edition: 36000..36009; the 2016 edition used 36000 for
  "beyond this hour"); 36001 is "unknown" (2016 edition, as deployed) and 36111 "unknown"
  (2020 edition); both, and the reserved 36010..36110, give None. Python datetimes have no
  leap second, so 36000..36009 (except 36001) fold onto the end of the hour. Note that the
  2020 edition would read 36001 as 0.1 s into a leap second: we follow the deployed 2016
  meaning, which errs on the side of "no timing".
"""

from __future__ import annotations

import calendar
import functools
from datetime import UTC, datetime, timedelta

MOY_INVALID = 527040
DSECOND_UNAVAILABLE = 65535
DSECOND_LEAP_FIRST = 60000
DSECOND_LEAP_LAST = 60999
TENTHS_PER_HOUR = 36000
TIME_MARK_LEAP_FIRST = 36000
TIME_MARK_LEAP_LAST = 36009
TIME_MARK_UNKNOWN_2016 = 36001
TIME_MARK_UNKNOWN = 36111
ROLLOVER_WINDOW = timedelta(minutes=30)
_HOUR = timedelta(hours=1)


def _utc(t: datetime) -> datetime:
    if t.tzinfo is None:
        raise ValueError(f"naive datetime {t!r}: J2735 times are UTC, give an aware datetime")
    return t.astimezone(UTC)


@functools.cache  # a few calls per message of every sender and receiver, few distinct years
def year_start(year: int) -> datetime:
    return datetime(year, 1, 1, tzinfo=UTC)


def minutes_in_year(year: int) -> int:
    return (366 if calendar.isleap(year) else 365) * 1440


def moy_and_dsecond(utc: datetime) -> tuple[int, int]:
    """(MinuteOfTheYear, DSecond ms) of an instant."""
    t = _utc(utc)
    since = t - year_start(t.year)
    moy = int(since.total_seconds() // 60)
    return moy, _dsecond_ms(t)


def dsecond(utc: datetime) -> int:
    """DSecond (ms in the minute) of an instant, for a message that carries no moy (a BSM's
    secMark)."""
    return _dsecond_ms(_utc(utc))


def _dsecond_ms(t: datetime) -> int:
    return t.second * 1000 + t.microsecond // 1000


def time_mark(utc: datetime) -> int:
    """TimeMark of an instant: tenths of a second in its hour, rounded to the nearest tenth
    (an instant in the hour's last 0.05 s becomes 0 of the next hour, never 36000)."""
    t = _utc(utc)
    tenths = round((t.minute * 60 + t.second) * 10 + t.microsecond / 100_000)
    return tenths % TENTHS_PER_HOUR


def time_mark_to_utc(tm: int, reference_utc: datetime) -> datetime | None:
    """The instant a TimeMark names, in the hour that puts it within +-30 min of the reference
    (the message's own time, else the receiver's clock). None for unknown (36001, 36111) and
    reserved values."""
    if tm == TIME_MARK_UNKNOWN_2016 or not 0 <= tm <= TIME_MARK_LEAP_LAST:
        return None
    tenths = min(tm, TENTHS_PER_HOUR)  # leap second: folded onto the end of the hour
    ref = _utc(reference_utc)
    hour_start = ref.replace(minute=0, second=0, microsecond=0)
    candidate = hour_start + timedelta(seconds=tenths / 10)
    if candidate - ref > ROLLOVER_WINDOW:
        candidate -= _HOUR
    elif ref - candidate > ROLLOVER_WINDOW:
        candidate += _HOUR
    return candidate


def resolve_year(moy: int, receiver_utc: datetime) -> int:
    """The year a MinuteOfTheYear belongs to: the receiver's year, or the one before/after
    when that puts the minute nearer the receiver's clock (New Year rollover)."""
    now = _utc(receiver_utc)
    candidates = [
        y for y in (now.year - 1, now.year, now.year + 1) if 0 <= moy < minutes_in_year(y)
    ]
    if not candidates:
        return now.year
    return min(candidates, key=lambda y: abs(year_start(y) + timedelta(minutes=moy) - now))


def moy_dsecond_to_utc(moy: int | None, dsecond_ms: int | None, year: int) -> datetime | None:
    """The instant of (moy, DSecond) in `year`; None if the minute is absent or invalid.

    An absent or unavailable DSecond gives the start of the minute (the minute is still
    known); a leap-second DSecond folds onto the end of the minute.
    """
    if moy is None or not 0 <= moy < minutes_in_year(year):
        return None
    minute = year_start(year) + timedelta(minutes=moy)
    if dsecond_ms is None or not 0 <= dsecond_ms <= DSECOND_LEAP_LAST:
        return minute
    return minute + timedelta(milliseconds=min(dsecond_ms, DSECOND_LEAP_FIRST))
