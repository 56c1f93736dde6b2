"""TrafficPredictor API: settings, odd input, red cell, 10 s prediction of ego and lead."""

from __future__ import annotations

import math

import numpy as np
import pytest
from pydantic import ValidationError

from rlrws.common.params import PAPER_TRAFFIC, TrafficParams
from rlrws.common.types import Phase, PhaseEvent, SignalTiming, VehicleState
from rlrws.prediction.predictor import TrafficPredictor
from rlrws.prediction.settings import PredictorSettings

P = PAPER_TRAFFIC
RED_LONG = SignalTiming(0.0, (PhaseEvent(Phase.RED, likely_end_s=100.0),))
GREEN_LONG = SignalTiming(0.0, (PhaseEvent(Phase.GREEN, likely_end_s=100.0),))


def _run_in(tp: TrafficPredictor, signal: SignalTiming | None, x0: float, v: float) -> float:
    """A few updates of an ego at constant speed; returns the last time."""
    t = 0.0
    for i in range(10):
        t = 0.2 * i
        tp.update(t, VehicleState(t, x0 + v * t, v), None, [], signal)
    return t


def test_settings_reject_unknown_keys_and_bad_values() -> None:
    with pytest.raises(ValidationError, match="process_noise"):
        PredictorSettings(process_noise=1.0)  # type: ignore[call-arg]
    with pytest.raises(ValidationError, match="ego_speed_std_mps"):
        PredictorSettings(ego_speed_std_mps=-1.0)
    with pytest.raises(ValidationError, match="sigma_kappa"):
        PredictorSettings(sigma_kappa=-47.0)  # Julier's 3 - n: negative centre weight
    with pytest.raises(ValueError, match="critical density"):
        TrafficPredictor(settings=PredictorSettings(free_flow_density_veh_per_m=0.05))
    with pytest.raises(ValueError, match="whole number"):
        TrafficPredictor(TrafficParams(window_m=510.0))


def test_prediction_shapes_and_grid() -> None:
    tp = TrafficPredictor()
    t = _run_in(tp, None, -300.0, 12.0)
    ego = VehicleState(t, -300.0 + 12.0 * t, 12.0)
    lead = VehicleState(t, ego.x_m + 30.0, 11.0)
    pred = tp.predict(t, ego, lead, None)
    assert pred.t0_s == t and pred.dt_s == P.dt_s
    for arr in (pred.ego_x_m, pred.ego_v_mps, pred.lead_x_m, pred.lead_v_mps, pred.lead_x_std_m):
        assert arr is not None and arr.shape == (101,) and np.all(np.isfinite(arr))
    assert pred.density_veh_per_m.shape == (101, 26) and pred.speed_mps.shape == (101, 26)
    np.testing.assert_allclose(np.diff(pred.cell_edges_m), 20.0)
    assert pred.cell_edges_m[0] % 20.0 == 0.0  # anchored to the road
    assert pred.cell_edges_m[1] <= ego.x_m < pred.cell_edges_m[2]  # the ego's cell is cell 1
    assert pred.cell_edges_m[-1] - ego.x_m >= P.window_m - P.cell_m
    assert pred.ego_x_m[0] == ego.x_m and pred.ego_v_mps[0] == ego.v_mps
    assert pred.lead_x_m[0] == lead.x_m and pred.lead_x_std_m[0] == 0.0
    assert np.all(pred.lead_x_std_m >= 0.0)
    assert np.all(np.diff(pred.ego_x_m) >= 0.0)
    np.testing.assert_allclose(pred.times_s()[-1], t + 10.0)
    no_lead = tp.predict(t, ego, None, None)
    assert no_lead.lead_x_m is None and no_lead.lead_v_mps is None and no_lead.lead_x_std_m is None


def test_red_cell_is_the_cell_before_the_bar_and_the_ego_stops_at_it() -> None:
    tp = TrafficPredictor()
    t = _run_in(tp, RED_LONG, -200.0, 14.0)
    ego = VehicleState(t, -200.0 + 14.0 * t, 14.0)
    pred = tp.predict(t, ego, None, RED_LONG)
    sc = int(np.flatnonzero(pred.cell_edges_m == 0.0)[0]) - 1
    assert pred.cell_edges_m[sc] == -20.0
    assert np.all(pred.speed_mps[1:, sc] == 0.0)
    assert pred.ego_x_m.max() < 0.0  # never over the bar on red
    # it comes up to the bar, slowing down as the interpolated speed goes to 0 there
    assert pred.ego_x_m[-1] > -15.0
    assert pred.ego_v_mps[-1] < 0.25 * pred.ego_v_mps.max()
    # the same approach on green drives through
    tp_green = TrafficPredictor()
    t = _run_in(tp_green, GREEN_LONG, -200.0, 14.0)
    pred_green = tp_green.predict(t, ego, None, GREEN_LONG)
    assert pred_green.ego_x_m[-1] > 50.0
    assert np.all(pred_green.speed_mps[1:, sc] > 0.0)


def test_no_red_cell_without_timing_or_past_the_bar() -> None:
    tp = TrafficPredictor()
    t = _run_in(tp, None, -200.0, 14.0)
    pred = tp.predict(t, VehicleState(t, -200.0 + 14.0 * t, 14.0), None, None)
    assert pred.ego_x_m[-1] > 0.0
    tp_past = TrafficPredictor()
    t = _run_in(tp_past, RED_LONG, 5.0, 10.0)  # ego already past the bar, light red
    pred = tp_past.predict(t, VehicleState(t, 5.0 + 10.0 * t, 10.0), None, RED_LONG)
    assert pred.cell_edges_m[0] >= 0.0
    assert pred.ego_x_m[-1] > pred.ego_x_m[0] + 100.0


def test_lead_sigma_grows_from_the_filter_uncertainty() -> None:
    """A lead waiting at a red about to end: its predicted position is uncertain, and less so
    once the filter has seen (connected vehicles) the cells it will drive through."""
    signal = SignalTiming(0.0, (PhaseEvent(Phase.RED, likely_end_s=3.0),))

    def lead_std(connected_speeds: list[float]) -> np.ndarray:
        tp = TrafficPredictor()
        for i in range(10):
            t = 0.2 * i
            ego = VehicleState(t, -150.0, 0.0)
            lead = VehicleState(t, -130.0, 0.0)
            conn = [VehicleState(t, -110.0 + 20.0 * k, s) for k, s in enumerate(connected_speeds)]
            tp.update(t, ego, lead, conn, signal)
        pred = tp.predict(
            1.8, VehicleState(1.8, -150.0, 0.0), VehicleState(1.8, -130.0, 0.0), signal
        )
        assert pred.lead_x_std_m is not None
        return pred.lead_x_std_m

    unseen = lead_std([])
    seen = lead_std([0.0, 0.0, 0.0, 0.0, 0.0])
    assert unseen[0] == 0.0 and unseen[-1] > 0.3  # measured now, uncertain later
    assert unseen[10] > unseen[2] > 0.0  # x[1] = x[0] + dt v_measured: std 0 too
    assert seen[-1] < 0.8 * unseen[-1]


def test_predict_does_not_change_the_filter_and_step_is_update_then_predict() -> None:
    tp = TrafficPredictor()
    t = _run_in(tp, RED_LONG, -300.0, 10.0)
    ego = VehicleState(t, -300.0 + 10.0 * t, 10.0)
    x_before, cov_before = tp.state, tp.covariance
    tp.predict(t + 0.5, ego, None, RED_LONG)  # also a prediction from a later time
    np.testing.assert_array_equal(tp.state[1], x_before[1])
    np.testing.assert_array_equal(tp.covariance, cov_before)
    twin = TrafficPredictor()
    _run_in(twin, RED_LONG, -300.0, 10.0)
    ego2 = VehicleState(t + 0.2, ego.x_m + 2.0, 10.0)
    a = tp.step(t + 0.2, ego2, None, [], RED_LONG)
    twin.update(t + 0.2, ego2, None, [], RED_LONG)
    b = twin.predict(t + 0.2, ego2, None, RED_LONG)
    np.testing.assert_array_equal(a.ego_x_m, b.ego_x_m)
    np.testing.assert_array_equal(a.speed_mps, b.speed_mps)


def test_predict_before_any_update_uses_the_free_flow_prior() -> None:
    pred = TrafficPredictor().predict(0.0, VehicleState(0.0, -400.0, 20.0), None, None)
    np.testing.assert_allclose(pred.speed_mps, P.v0_mps)
    assert pred.ego_x_m[-1] == pytest.approx(-400.0 + 2.0 + 99 * 0.1 * P.v0_mps)


def test_odd_input_never_raises_and_non_finite_is_ignored() -> None:
    tp = TrafficPredictor()
    nan = math.nan
    tp.update(0.0, VehicleState(0.0, -200.0, 10.0), None, [], RED_LONG)
    before = tp.state[1]
    tp.update(0.2, VehicleState(0.2, nan, 10.0), None, [], RED_LONG)  # bad ego: nothing
    tp.update(nan, VehicleState(0.2, -198.0, 10.0), None, [], RED_LONG)
    np.testing.assert_array_equal(tp.state[1], before)
    odd = [
        VehicleState(0.4, -190.0, math.inf),
        VehicleState(nan, -150.0, 5.0),
        VehicleState(0.4, 1e9, 5.0),  # far outside the window
        VehicleState(0.4, -5000.0, 5.0),
        VehicleState(-100.0, -150.0, 5.0),  # stale
        VehicleState(0.4, -150.0, -3.0),  # reversing: clipped to 0
        VehicleState(0.4, -140.0, 80.0),  # far above v0: clipped
        None,  # type: ignore[list-item]
    ]
    tp.update(0.4, VehicleState(0.4, -196.0, 0.0), VehicleState(0.4, nan, 1.0), odd, RED_LONG)
    tp.update(0.6, VehicleState(0.6, 30.0, 12.0), None, [], RED_LONG)  # jumped past the bar
    tp.update(0.4, VehicleState(0.4, 30.0, 12.0), None, [], None)  # time ran back
    tp.update(1e6, VehicleState(1e6, 30.0, 0.0), None, [], None)  # long gap
    rho, v = tp.state
    assert np.all(np.isfinite(rho)) and np.all(np.isfinite(v))
    pred = tp.predict(1e6, VehicleState(1e6, 30.0, 0.0), VehicleState(1e6, nan, 0.0), RED_LONG)
    assert pred.lead_x_m is None
    with pytest.raises(ValueError, match="finite"):
        tp.predict(1e6, VehicleState(1e6, nan, 0.0), None, None)


def test_step_at_update_times_uses_the_estimate_not_the_prior() -> None:
    """Update times that do not add up exactly (0.1 + 0.2 != 0.3) must not lose the estimate."""
    tp = TrafficPredictor()
    t = 0.0
    for _ in range(30):
        t += 0.2  # accumulates rounding, as a real clock would
        ego = VehicleState(t, -400.0, 0.0)  # stopped at the start of window cell 1: y = v_0
        pred = tp.step(t, ego, None, [], None)
    np.testing.assert_array_equal(pred.speed_mps[0], tp.state[1])
    assert pred.speed_mps[0, 0] < 0.5 * P.v0_mps  # not the free-flow prior
