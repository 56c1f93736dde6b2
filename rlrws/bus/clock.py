"""Clocks: one interface, a wall clock and a simulated clock, and timer schedules.

Clock time is seconds: simulated seconds since the scenario's t = 0 in the rig, Unix seconds
in a vehicle. Every clock maps its time to UTC so that J2735 time fields can be computed from
it and converted back.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from datetime import UTC, datetime, timedelta
from typing import Protocol

UNIX_EPOCH = datetime(1970, 1, 1, tzinfo=UTC)


class Clock(Protocol):
    """What every component reads time from."""

    @property
    def utc_epoch(self) -> datetime:
        """The UTC instant of clock time 0."""
        ...

    def now_s(self) -> float:
        """The current clock time in seconds."""
        ...

    def utc_at(self, t_s: float) -> datetime:
        """The UTC instant of clock time `t_s`."""
        ...


def _check_utc(utc_epoch: datetime) -> datetime:
    if utc_epoch.tzinfo is None or utc_epoch.utcoffset() != timedelta(0):
        raise ValueError(f"utc_epoch {utc_epoch!r} must be timezone-aware UTC")
    return utc_epoch


class WallClock:
    """Wall time relative to a shared epoch: t = time.time() - epoch_unix_s.

    In the field epoch_unix_s is 0 and t is Unix seconds. In a realtime run the rig picks the
    epoch and passes it to every process; utc_epoch (the scenario's UTC of t = 0) may differ
    from the wall UTC of the epoch, so a scenario can test a year rollover at any real date.
    """

    def __init__(self, utc_epoch: datetime | None = None, epoch_unix_s: float = 0.0) -> None:
        self.epoch_unix_s = epoch_unix_s
        default = UNIX_EPOCH + timedelta(seconds=epoch_unix_s)
        self._utc_epoch = _check_utc(utc_epoch if utc_epoch is not None else default)

    @property
    def utc_epoch(self) -> datetime:
        return self._utc_epoch

    def now_s(self) -> float:
        return time.time() - self.epoch_unix_s

    def utc_at(self, t_s: float) -> datetime:
        return self._utc_epoch + timedelta(seconds=t_s)

    def wall_unix_at(self, t_s: float) -> float:
        """The Unix time at which this clock reads `t_s` (used to sleep until it)."""
        return self.epoch_unix_s + t_s


class SimClock:
    """Simulated time, advanced only by the lockstep runtime (never by reading it)."""

    def __init__(self, utc_epoch: datetime = UNIX_EPOCH, start_s: float = 0.0) -> None:
        self._utc_epoch = _check_utc(utc_epoch)
        self._now_s = start_s

    @property
    def utc_epoch(self) -> datetime:
        return self._utc_epoch

    def now_s(self) -> float:
        return self._now_s

    def utc_at(self, t_s: float) -> datetime:
        return self._utc_epoch + timedelta(seconds=t_s)

    def advance_to(self, t_s: float) -> None:
        """Move the clock to `t_s`; simulated time never runs backwards."""
        if t_s < self._now_s:
            raise ValueError(f"simulated time cannot go back from {self._now_s} to {t_s}")
        self._now_s = t_s


@dataclass(slots=True)
class Timer:
    """A periodic timer firing at phase_s + k * period_s (never accumulated, so no drift)."""

    period_s: float
    handler: Callable[[float], None]
    phase_s: float = 0.0
    k: int = field(default=0)
    sends: bool = True
    """False: the handler does not publish (lockstep then knows the node is silent until its
    next sending timer; publishing anyway is refused). A handler that publishes only in some
    states may set it as its state changes (read at each firing and each ack)."""
    due_s: float = field(init=False, repr=False, compare=False)
    """The time of the next firing, phase_s + k * period_s: kept as `k` moves (`_at`), as
    the lockstep queue reads it for every timer at every event it pops."""

    def __post_init__(self) -> None:
        if not (math.isfinite(self.period_s) and self.period_s > 0):
            raise ValueError(f"timer period_s must be a positive number, got {self.period_s}")
        if not math.isfinite(self.phase_s):
            raise ValueError(f"timer phase_s must be finite, got {self.phase_s}")
        self._at(self.k)

    def _at(self, k: int) -> None:
        self.k = k
        self.due_s = self.phase_s + k * self.period_s

    def start_at(self, t_s: float) -> None:
        """Make the next firing the first tick at or after `t_s`."""
        k = max(0, math.ceil((t_s - self.phase_s) / self.period_s))
        while k > 0 and self.phase_s + (k - 1) * self.period_s >= t_s:
            k -= 1
        while self.phase_s + k * self.period_s < t_s:
            k += 1
        self._at(k)

    def fired(self) -> None:
        """Move to the next tick."""
        self._at(self.k + 1)
