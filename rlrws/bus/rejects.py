"""Counting and logging rejected inputs without flooding the log.

A 10 Hz stream of garbage must be visible (counted, and logged with the reason) but must not
write ten lines a second: the first few are logged, then every LOG_EVERY-th.
"""

from __future__ import annotations

import logging
from collections import Counter

LOG_FIRST = 5
LOG_EVERY = 100


def reject(counters: Counter[str], kind: str, why: str, log: logging.Logger) -> None:
    """Count one rejected `kind` input as `<kind>.rejected` and log it if it is due."""
    key = f"{kind}.rejected"
    counters[key] += 1
    n = counters[key]
    if n <= LOG_FIRST or n % LOG_EVERY == 0:
        log.warning("rejected %s input (%d so far): %s", kind, n, why)
