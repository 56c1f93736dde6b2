"""Wall-clock cost of the prediction's public calls, for `rlrws.bench` and the report.

A fixed scene (ego approaching a red light behind a lead, two connected vehicles ahead) is
run through `TrafficPredictor.update` and `.predict` exactly as the warner calls them, every
0.2 s of scene time; each call is timed on its own with `time.perf_counter`.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from rlrws.common.params import PAPER_TRAFFIC, TrafficParams
from rlrws.common.types import Phase, PhaseEvent, SignalTiming, VehicleState
from rlrws.prediction.predictor import PredictorSettings, TrafficPredictor


@dataclass(frozen=True, slots=True)
class PredictionTimings:
    """Median and 90th percentile in milliseconds over `n_calls` calls each."""

    n_calls: int
    update_ms_p50: float
    update_ms_p90: float
    predict_ms_p50: float
    predict_ms_p90: float


def time_prediction(
    n_calls: int = 200,
    params: TrafficParams = PAPER_TRAFFIC,
    settings: PredictorSettings | None = None,
) -> PredictionTimings:
    """Time `update` (0.2 s of UKF prediction + one update) and `predict` (10 s look-ahead)."""
    if n_calls < 1:
        raise ValueError(f"n_calls must be >= 1, got {n_calls}")
    predictor = TrafficPredictor(params, settings)
    signal = SignalTiming(
        0.0,
        (
            PhaseEvent(Phase.GREEN, likely_end_s=4.0),
            PhaseEvent(Phase.YELLOW, likely_end_s=7.0),
            PhaseEvent(Phase.RED, likely_end_s=37.0),
        ),
    )
    update_s, predict_s = [], []
    x_m, v_mps = -450.0, 14.0
    for i in range(n_calls):
        t = i * params.update_period_s
        ego = VehicleState(t, x_m, v_mps)
        lead = VehicleState(t, x_m + 35.0, v_mps)
        connected = [VehicleState(t, x_m + 120.0, 10.0), VehicleState(t, x_m + 260.0, 6.0)]
        t0 = time.perf_counter()
        predictor.update(t, ego, lead, connected, signal)
        t1 = time.perf_counter()
        predictor.predict(t, ego, lead, signal)
        t2 = time.perf_counter()
        update_s.append(t1 - t0)
        predict_s.append(t2 - t1)
        x_m += v_mps * params.update_period_s
        if x_m > -30.0:
            x_m = -450.0
    u, p = 1e3 * np.array(update_s), 1e3 * np.array(predict_s)
    return PredictionTimings(
        n_calls=n_calls,
        update_ms_p50=float(np.median(u)),
        update_ms_p90=float(np.percentile(u, 90)),
        predict_ms_p50=float(np.median(p)),
        predict_ms_p90=float(np.percentile(p, 90)),
    )
