"""Counting and logging rejected inputs without flooding the log.

A stream of garbage must be visible (counted, and logged with the reason) but must not write
a line per message: a flood of 100k datagrams would write 100k lines. Per kind of line the
first LOG_FIRST are logged, then at most one every LOG_INTERVAL_S, which says how many were
not logged since the line before (`LogLimiter`). The counters count every one.
"""

from __future__ import annotations

import logging
import threading
import time
from collections import Counter
from collections.abc import Callable

LOG_FIRST = 5
LOG_INTERVAL_S = 10.0


class LogLimiter:
    """Warnings through `log`, limited per kind; safe from several threads (a node's
    samples arrive on Zenoh's). `clock`: seconds, monotonic."""

    def __init__(
        self,
        log: logging.Logger,
        interval_s: float = LOG_INTERVAL_S,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self._log = log
        self._interval_s = interval_s
        self._clock = clock
        self._lock = threading.Lock()
        self._seen: Counter[str] = Counter()
        self._suppressed: Counter[str] = Counter()
        self._last_s: dict[str, float] = {}

    def warning(self, kind: str, message: str, *args: object) -> None:
        """Log `message % args` if this line of `kind` is due; else count it as suppressed."""
        with self._lock:
            self._seen[kind] += 1
            now_s = self._clock()
            first = self._seen[kind] <= LOG_FIRST
            if not first and now_s - self._last_s[kind] < self._interval_s:
                self._suppressed[kind] += 1
                return
            self._last_s[kind] = now_s
            suppressed = self._suppressed.pop(kind, 0)
        if suppressed:
            message += " (%d more not logged since the last line)"
            args = (*args, suppressed)
        self._log.warning(message, *args)


def reject(counters: Counter[str], kind: str, why: str, log: LogLimiter) -> None:
    """Count one rejected `kind` input as `<kind>.rejected` and log it if it is due."""
    key = f"{kind}.rejected"
    counters[key] += 1
    log.warning(key, "rejected %s input (%d so far): %s", kind, counters[key], why)
