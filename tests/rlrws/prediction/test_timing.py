"""The timing helper runs the public API and reports sane (not asserted-fast) numbers."""

from __future__ import annotations

import math

import pytest

from rlrws.prediction.timing import time_prediction


def test_time_prediction_reports_positive_percentiles() -> None:
    t = time_prediction(n_calls=5)
    assert t.n_calls == 5
    for value in (t.update_ms_p50, t.update_ms_p90, t.predict_ms_p50, t.predict_ms_p90):
        assert math.isfinite(value) and value > 0.0
    assert t.update_ms_p90 >= t.update_ms_p50 and t.predict_ms_p90 >= t.predict_ms_p50


def test_time_prediction_rejects_no_calls() -> None:
    with pytest.raises(ValueError, match="n_calls"):
        time_prediction(n_calls=0)
