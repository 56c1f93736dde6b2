"""What the warner believed against the truth: NEES and NIS on a filter whose true covariance
is known, the lead prediction error by horizon and the cells' truth from SUMO's vehicles."""

from __future__ import annotations

import numpy as np
import pytest
from msgspec.structs import replace
from support.believed import lead_prediction as _prediction
from support.believed import truth as _truth
from support.believed import truth_track as _track
from support.believed import vehicle as _vehicle

from hil.judge.prediction_quality import (
    TruthTrack,
    cell_truth,
    chi2_band,
    consistency,
    estimate_nees,
    normalised_square,
    prediction_quality,
)
from hil.scenarios.metric_names import CONSISTENCY_KEYS, is_metric_name, metric_kind
from hil.scenarios.model import Check
from rlrws.common.types import FilterEstimate
from rlrws.messages.prediction import EstimateMessage, PredictionMessage

DT_S = 0.1
F = np.array([[1.0, DT_S], [0.0, 1.0]])  # constant velocity
H = np.array([[1.0, 0.0]])  # position measured
Q_TRUE = np.diag([0.01, 0.04])
R_TRUE = np.array([[0.25]])


def _kalman(q_filter: np.ndarray, seed: int, steps: int = 60) -> tuple[float, float]:
    """One run of a linear-Gaussian system (noise Q_TRUE, R_TRUE) under a Kalman filter
    assuming process noise `q_filter`: the NEES (against the simulated truth) and the NIS of
    its last step."""
    rng = np.random.default_rng(seed)
    x_true = np.array([0.0, 10.0])
    p = np.eye(2)
    x = x_true + rng.multivariate_normal(np.zeros(2), p)  # the prior is the truth's law
    for _ in range(steps):
        x_true = F @ x_true + rng.multivariate_normal(np.zeros(2), Q_TRUE)
        z = H @ x_true + rng.multivariate_normal(np.zeros(1), R_TRUE)
        x, p = F @ x, F @ p @ F.T + q_filter
        s = H @ p @ H.T + R_TRUE
        y = z - H @ x
        k = p @ H.T @ np.linalg.inv(s)
        x, p = x + k @ y, (np.eye(2) - k @ H) @ p
    return normalised_square(x - x_true, p), normalised_square(y, s)


def _monte_carlo(q_filter: np.ndarray, runs: int = 200) -> tuple[list[float], list[float]]:
    """The last step's NEES and NIS of independent runs (so the chi-square band's
    independence holds, which successive steps of one run would not give)."""
    results = [_kalman(q_filter, seed) for seed in range(runs)]
    return [r[0] for r in results], [r[1] for r in results]


def test_a_correct_filter_s_nees_and_nis_land_in_the_chi_square_band() -> None:
    nees, nis = _monte_carlo(Q_TRUE)
    summary = consistency(nees, [2] * len(nees))
    assert summary["in_band"], summary
    assert summary["band_low"] < 2.0 < summary["band_high"]
    assert summary["share_in_band"] == pytest.approx(0.95, abs=0.04)
    nis_summary = consistency(nis, [1] * len(nis))
    assert nis_summary["in_band"], nis_summary


def test_a_mistuned_filter_falls_out_of_the_band_on_the_side_of_its_error() -> None:
    nees, nis = _monte_carlo(Q_TRUE / 50)
    overconfident = consistency(nees, [2] * len(nees))
    assert not overconfident["in_band"]
    assert overconfident["mean"] > overconfident["band_high"]
    assert consistency(nis, [1] * len(nis))["mean"] > 1.0
    nees, _ = _monte_carlo(Q_TRUE * 50)
    underconfident = consistency(nees, [2] * len(nees))
    assert not underconfident["in_band"]
    assert underconfident["mean"] < underconfident["band_low"]


def test_consistency_of_nothing_and_bad_input() -> None:
    empty = consistency([], [])
    assert empty["samples"] == 0 and empty["mean"] is None
    assert set(empty) == set(CONSISTENCY_KEYS)
    with pytest.raises(ValueError, match="3 statistics for 2 dimensions"):
        consistency([1.0, 2.0, 3.0], [1, 1])
    with pytest.raises(ValueError, match="at least 1"):
        consistency([1.0], [0])
    assert normalised_square(np.ones(2), np.zeros((2, 2))) is None  # singular


def test_consistency_asks_scipy_for_each_dimension_s_band_once(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    from scipy.stats import chi2

    asked: list[int] = []
    ppf = chi2.ppf

    def counted(q: float, dof: int) -> float:
        asked.append(dof)
        return float(ppf(q, dof))

    monkeypatch.setattr(chi2, "ppf", counted)
    chi2_band.cache_clear()
    try:
        values, dofs = [0.5, 1.5, 3.0, 9.0] * 50, [1, 2] * 100  # a run's NEES: hundreds
        summary = consistency(values, dofs)
        again = consistency(values, dofs)
    finally:
        chi2_band.cache_clear()  # the other tests get scipy's own bands
    assert sorted(asked) == [1, 1, 2, 2, 300, 300]  # each sample's band, then the mean's
    assert summary == again and summary["share_in_band"] == 0.75
    tail = (1.0 - 0.95) / 2.0
    assert chi2_band(2) == (float(ppf(tail, 2)), float(ppf(1.0 - tail, 2)))


def test_the_lead_error_by_horizon_is_the_distance_to_that_vehicle_then() -> None:
    track = _track()
    samples = [
        PredictionMessage.of(0.0, _prediction(0.0, 2.0), None),
        PredictionMessage.of(1.0, _prediction(1.0, -4.0), None),
    ]
    quality = prediction_quality(samples, track)
    assert quality["samples"] == 2 and quality["with_lead"] == 2
    h1 = quality["lead_error"]["h1s"]
    assert h1["n"] == 2
    assert h1["x_m_p50"] == pytest.approx(3.0)
    assert h1["x_m_p95"] == pytest.approx(3.9)
    assert h1["v_mps_p50"] == pytest.approx(1.0)
    # the truth runs to 11.9 s: 10 s after either t0 is on it
    assert quality["lead_error"]["h10s"]["n"] == 2
    short = prediction_quality(samples, _track(steps=60))  # the truth ends at 5.9 s
    assert short["lead_error"]["h5s"]["n"] == 1 and short["lead_error"]["h10s"]["n"] == 0
    for h in ("h1s", "h2s", "h5s", "h10s"):
        assert is_metric_name(f"prediction_quality.lead_error.{h}.x_m_p95")
    assert is_metric_name("prediction_quality.nees.speed.in_band")
    assert is_metric_name("prediction_quality.nis.per_dof_mean")
    assert not is_metric_name("prediction_quality.lead_error.h3s.x_m_p95")
    assert not is_metric_name("prediction_quality.nees.lead.mean")
    # a check compares a score as what it is: `in_band` is true or false, the rest numbers
    assert metric_kind("prediction_quality.nees.speed.in_band") == "boolean"
    assert metric_kind("prediction_quality.nis.in_band") == "boolean"
    assert metric_kind("prediction_quality.nis.per_dof_mean") == "number"
    Check(name="consistent", metric="prediction_quality.nis.in_band", op="==", limit=True)
    with pytest.raises(ValueError, match="true or false"):
        Check(name="x", metric="prediction_quality.nis.in_band", op=">=", limit=1.0)


def test_without_a_lead_in_the_truth_nothing_is_scored() -> None:
    track = TruthTrack()
    for k in range(120):
        track.add(_truth(k * DT_S, [_vehicle("ego", -200.0, 0.0)], lead=None))
    quality = prediction_quality([PredictionMessage.of(0.0, _prediction(0.0, 0.0), None)], track)
    assert all(v["n"] == 0 and v["x_m_p50"] is None for v in quality["lead_error"].values())


def _estimate(
    first_edge_m: float, density: np.ndarray, speed: np.ndarray, var: np.ndarray
) -> EstimateMessage:
    """An estimate over 20 m cells from `first_edge_m`, with a diagonal covariance `var` and
    an innovation (1, -2) of covariance diag(1, 4)."""
    return EstimateMessage.of(
        FilterEstimate(
            t_s=0.0,
            first_edge_m=first_edge_m,
            cell_m=20.0,
            density_veh_per_m=density,
            speed_mps=speed,
            covariance=np.diag(var),
            innovation_t_s=0.0,
            innovation=np.array([1.0, -2.0]),
            innovation_covariance=np.diag([1.0, 4.0]),
        )
    )


def test_the_cells_truth_counts_the_ego_lane_s_vehicles_before_the_bar() -> None:
    vehicles = [
        _vehicle("ego", -55.0, 8.0),
        _vehicle("a", -45.0, 6.0),  # [-60, -40) holds the ego and a
        _vehicle("b", -10.0, 2.0),  # [-20, 0)
        _vehicle("c", -12.0, 4.0, lane="in_1"),  # another lane: not counted
        _vehicle("d", 5.0, 9.0),  # beyond the bar: its cell is not compared
    ]
    step = TruthTrack()
    step.add(_truth(0.0, vehicles))
    n = 4  # cells [-60, -40), [-40, -20), [-20, 0), [0, 20)
    est = _estimate(-60.0, np.full(n, 0.05), np.full(n, 5.0), np.full(2 * n, 1.0))
    truth = cell_truth(est, step.at(0.0))
    assert truth is not None
    cells, density, speed = truth
    assert list(cells) == [0, 1, 2]
    assert density == pytest.approx([0.1, 0.0, 0.05])
    assert speed[0] == pytest.approx(7.0) and np.isnan(speed[1]) and speed[2] == pytest.approx(2.0)
    nees = estimate_nees(est, step.at(0.0))
    # unit variances: the sum of squared errors of the compared components
    assert nees["density"] == (pytest.approx(0.05**2 + 0.05**2 + 0.0), 3)
    assert nees["speed"] == (pytest.approx(2.0**2 + 3.0**2), 2)
    assert nees["joint"][1] == 5
    assert nees["joint"][0] == pytest.approx(nees["density"][0] + nees["speed"][0])


def test_nis_is_taken_once_per_update() -> None:
    est = _estimate(-60.0, np.full(4, 0.05), np.full(4, 5.0), np.full(8, 1.0))
    same = [
        replace(PredictionMessage.of(t, _prediction(t, 0.0), None), estimate=est)
        for t in (0.0, 1.0)
    ]
    nis = prediction_quality(same, _track())["nis"]
    assert nis["samples"] == 1
    assert nis["mean"] == pytest.approx(1.0 + 1.0)  # 1^2/1 + 2^2/4
    assert nis["dof_mean"] == 2.0


def test_every_score_prediction_quality_produces_is_a_metric_name() -> None:
    est = _estimate(-60.0, np.full(4, 0.05), np.full(4, 5.0), np.full(8, 1.0))
    sample = PredictionMessage.of(0.0, _prediction(0.0, 1.0), None)
    quality = prediction_quality([replace(sample, estimate=est)], _track())

    def dotted(value: object, prefix: str) -> list[str]:
        if isinstance(value, dict):
            return [name for k, v in value.items() for name in dotted(v, f"{prefix}.{k}")]
        return [prefix]

    names = dotted(quality, "prediction_quality")
    assert len(names) == 3 + 4 * 5 + 3 * 8 + 8
    assert all(is_metric_name(name) for name in names), [n for n in names if not is_metric_name(n)]
