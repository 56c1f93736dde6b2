"""Rejected inputs: every one counted; per kind the first few logged, then at most one line
every LOG_INTERVAL_S, which says how many were not logged since the line before."""

from __future__ import annotations

import logging
from collections import Counter

import pytest

from rlrws.bus.rejects import LOG_FIRST, LOG_INTERVAL_S, LogLimiter, reject


class _Clock:
    def __init__(self) -> None:
        self.now_s = 0.0

    def __call__(self) -> float:
        return self.now_s


def test_a_flood_of_rejects_is_counted_whole_and_logged_a_line_per_interval(
    caplog: pytest.LogCaptureFixture,
) -> None:
    counters: Counter[str] = Counter()
    clock = _Clock()
    limiter = LogLimiter(logging.getLogger("test-rejects"), clock=clock)
    with caplog.at_level(logging.WARNING, logger="test-rejects"):
        for _ in range(100_000):  # a flood within one interval
            reject(counters, "v2x", "not a MessageFrame", limiter)
        assert len(caplog.records) == LOG_FIRST
        clock.now_s = LOG_INTERVAL_S
        reject(counters, "v2x", "not a MessageFrame", limiter)
        reject(counters, "v2x", "not a MessageFrame", limiter)
    assert counters["v2x.rejected"] == 100_002
    messages = [r.getMessage() for r in caplog.records]
    assert len(messages) == LOG_FIRST + 1
    assert messages[0] == "rejected v2x input (1 so far): not a MessageFrame"
    assert messages[-1] == (
        f"rejected v2x input (100001 so far): not a MessageFrame "
        f"({100_000 - LOG_FIRST} more not logged since the last line)"
    )


def test_each_kind_has_its_own_limit(caplog: pytest.LogCaptureFixture) -> None:
    counters: Counter[str] = Counter()
    limiter = LogLimiter(logging.getLogger("test-rejects"), clock=_Clock())
    with caplog.at_level(logging.WARNING, logger="test-rejects"):
        for _ in range(50):
            reject(counters, "v2x", "junk", limiter)
            reject(counters, "gnss", "junk", limiter)
    assert len(caplog.records) == 2 * LOG_FIRST
    assert counters == {"v2x.rejected": 50, "gnss.rejected": 50}
