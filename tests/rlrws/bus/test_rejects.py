"""Rejected inputs: every one counted, the first few and then every LOG_EVERY-th logged."""

from __future__ import annotations

import logging
from collections import Counter

import pytest

from rlrws.bus.rejects import LOG_EVERY, LOG_FIRST, reject


def test_counts_every_reject_and_logs_a_few(caplog: pytest.LogCaptureFixture) -> None:
    counters: Counter[str] = Counter()
    log = logging.getLogger("test-rejects")
    with caplog.at_level(logging.WARNING, logger="test-rejects"):
        for _ in range(LOG_EVERY):
            reject(counters, "truth", "t_s: field required", log)
    assert counters["truth.rejected"] == LOG_EVERY
    assert len(caplog.records) == LOG_FIRST + 1
    assert "rejected truth input (1 so far): t_s" in caplog.records[0].getMessage()
