"""UKF pieces: sigma-point weights at n = 50, square root, window shift, long-run health."""

from __future__ import annotations

import numpy as np
from scipy.linalg import cholesky

from rlrws.common.params import PAPER_TRAFFIC
from rlrws.common.types import Phase, PhaseEvent, SignalTiming, VehicleState
from rlrws.prediction.interpolation import measurement_matrix, vehicle_speed
from rlrws.prediction.predictor import TrafficPredictor
from rlrws.prediction.ukf import BatchSigmaPoints, robust_sqrt

P = PAPER_TRAFFIC


def test_sigma_weights_are_sane_at_dimension_50() -> None:
    pts = BatchSigmaPoints(50, alpha=1.0, beta=0.0, kappa=0.0, sqrt_method=robust_sqrt)
    assert pts.num_sigmas() == 101
    assert pts.Wm[0] == 0.0 and pts.Wc[0] == 0.0
    np.testing.assert_allclose(pts.Wm[1:], 0.01)
    np.testing.assert_allclose(pts.Wc, pts.Wm)
    assert abs(np.sum(pts.Wm) - 1.0) < 1e-12
    rng = np.random.default_rng(1)
    a = rng.normal(size=(50, 50))
    cov = a @ a.T + 50 * np.eye(50)
    x = rng.normal(size=50)
    sig = pts.sigma_points(x, cov)
    mean = pts.Wm @ sig
    np.testing.assert_allclose(mean, x, atol=1e-10)
    np.testing.assert_allclose(((sig - mean).T * pts.Wc) @ (sig - mean), cov, atol=1e-9)


def test_robust_sqrt_factors_pd_and_repairs_indefinite() -> None:
    rng = np.random.default_rng(2)
    a = rng.normal(size=(6, 6))
    pd = a @ a.T + np.eye(6)
    u = robust_sqrt(pd)
    np.testing.assert_allclose(u.T @ u, pd, atol=1e-10)
    assert np.array_equal(u, cholesky(pd, lower=False))  # the same factor, to the bit
    indefinite = pd - 2.0 * np.outer(a[0], a[0])  # one negative eigenvalue
    assert np.linalg.eigvalsh(indefinite).min() < 0
    u = robust_sqrt(indefinite)
    assert np.all(np.isfinite(u))
    assert np.linalg.eigvalsh(u.T @ u).min() >= 0.0


def test_interpolation_is_the_papers_downstream_edge_reading() -> None:
    v = np.arange(10.0, 15.0)[None, :]  # v_j = 10 + j, 5 cells
    rows = np.zeros(6, dtype=np.intp)
    s = np.array([0.5, 1.0, 2.25, 3.999, 5.0, -3.0])
    y = vehicle_speed(v, rows, s)
    # in cell J at fraction alpha: alpha v_J + (1 - alpha) v_{J-1}; v_{-1} = v_0; beyond: v_4
    np.testing.assert_allclose(y, [10.0, 10.0, 11.25, 12.999, 14.0, 10.0], atol=1e-12)
    h = measurement_matrix(s, 5)
    np.testing.assert_allclose(h.sum(axis=1), 1.0)
    assert np.all(h[:, :5] == 0.0)  # speeds only, no density
    state = np.concatenate((np.full(5, 0.02), v[0]))
    np.testing.assert_allclose(h @ state, y, atol=1e-12)


def _red_green(t0_s: float) -> SignalTiming:
    return SignalTiming(t0_s, (PhaseEvent(Phase.RED, likely_end_s=t0_s + 10.0),))


def test_window_slides_by_whole_cells_and_shifts_the_estimate() -> None:
    tp = TrafficPredictor()
    tp.update(0.0, VehicleState(0.0, -300.0, 5.0), VehicleState(0.0, -250.0, 3.0), [], None)
    assert tp.first_cell == -16  # the cell behind the ego's cell [-300, -280)
    _, v_before = tp.state
    p_before = tp.covariance
    tp._ukf.shift(2)  # what a 40 m advance does, without the time update
    _, v_after = tp.state
    np.testing.assert_allclose(v_after[:-2], v_before[2:])
    np.testing.assert_allclose(v_after[-2:], P.v0_mps)
    n = tp.n_cells
    np.testing.assert_allclose(
        tp.covariance[n : 2 * n - 2, n : 2 * n - 2], p_before[n + 2 :, n + 2 :]
    )
    assert tp.covariance[2 * n - 1, 2 * n - 1] == tp.settings.initial_std_speed_mps**2
    # the API path: ego 45 m further on slides the window by two cells
    tp.update(3.0, VehicleState(3.0, -255.0, 15.0), None, [], None)
    assert tp.first_cell == -14


def test_covariance_stays_spd_and_state_physical_over_a_long_run() -> None:
    """2000 updates (400 s): signal cycles, the ego stops, passes the bar, odd measurements."""
    rng = np.random.default_rng(8)
    tp = TrafficPredictor()
    x = -480.0
    for i in range(2000):
        t = 0.2 * i
        cycle = t % 60.0
        signal = SignalTiming(
            t,
            (
                PhaseEvent(Phase.GREEN if cycle < 30 else Phase.RED, likely_end_s=t + 1.0),
                PhaseEvent(Phase.YELLOW, likely_end_s=t + 4.0),
            ),
        )
        speed = 0.0 if (cycle > 30 and -60 < x < 0) else float(rng.uniform(0.0, 30.0))
        ego = VehicleState(t, x, speed)
        lead = VehicleState(t, x + rng.uniform(5.0, 80.0), float(rng.uniform(0.0, 30.0)))
        connected = [VehicleState(t, x + float(d), float(rng.uniform(0, 26))) for d in (120, 300)]
        tp.update(t, ego, lead, connected, signal)
        x += 0.2 * speed
        if x > 300.0:
            x = -480.0
        rho_est, v_est = tp.state
        assert rho_est.min() >= 0.0 and rho_est.max() <= P.rho_jam_veh_per_m
        assert v_est.min() >= 0.0 and v_est.max() <= P.v0_mps
        if i % 100 == 0:
            cov = tp.covariance
            np.testing.assert_array_equal(cov, cov.T)
            assert np.linalg.eigvalsh(cov).min() > 0.0
            assert np.all(np.isfinite(cov))


def test_the_predictors_filter_uses_the_non_negative_weights() -> None:
    kf = TrafficPredictor()._ukf.kf
    assert kf.x.shape == (52,)  # 26 cells: the cell behind the ego and 500 m ahead
    assert np.all(kf.Wm >= 0.0) and np.all(kf.Wc >= 0.0)
    assert kf.Wm.max() == np.float64(1.0 / 104.0)


def test_rollout_interpolation_equals_the_measurement_matrix_on_every_row() -> None:
    rng = np.random.default_rng(9)
    v = np.asfortranarray(rng.uniform(0.0, 24.6, (3, 26)))  # the rollout's layout
    rows = rng.integers(0, 3, 200)
    s = rng.uniform(-2.0, 28.0, 200)
    h = measurement_matrix(s, 26)
    states = np.concatenate((np.zeros((3, 26)), v), axis=1)
    expected = np.einsum("ij,ij->i", h, states[rows])
    np.testing.assert_allclose(vehicle_speed(v, rows, s), expected, atol=1e-12)
