"""What the warner believed, against SUMO's truth: `prediction_quality` in metrics.json.

The warner publishes, beside each warning, the prediction it planned against and its traffic
filter's estimate (`rlrws.messages.prediction.PredictionMessage`, `P/warner/prediction`). The
rig keeps SUMO's truth of every step (`TruthTrack`) and scores each sample against it:

- Lead prediction error by horizon h (1, 2, 5, 10 s): for a sample whose prediction has a lead
  (made at t0) and a truth with a lead at t0 (SUMO's nearest vehicle ahead of the ego in its
  lane: the one the radar sees), |predicted lead position at t0 + h - that vehicle's rear
  bumper at t0 + h| (m) and |predicted lead speed - its speed| (m/s), while the vehicle is on
  the ego's route. Per horizon: the count and the 50th and 95th percentiles (`lead_error`,
  keys `h1s`, `h2s`, `h5s`, `h10s`).
- NEES (normalised estimation error squared) of the filter's estimate at its time t_f against
  the truth at t_f, on the cells of the window that lie wholly before the stop bar (the ego's
  ingress lane: beyond the bar the filter is fed nothing). The truth of a cell is computed from
  SUMO's vehicles on the ego's ingress lane whose front bumper is in it (the warner places
  every vehicle by the position it reports, its front): its density is their count over the
  cell's length (veh/m; an empty cell has density 0), its speed their mean speed (m/s; an
  empty cell has no vehicle speed and its speed is not compared). With e the estimate minus
  that truth on the compared components and P their block of the filter's covariance,
  NEES = e^T P^-1 e, of dimension d = the number of components. `nees.joint` compares the
  densities of all those cells and the speeds of the occupied ones, `nees.density` the
  densities alone, `nees.speed` the speeds alone. A consistent filter's NEES is chi-square
  with d degrees of freedom.
- NIS (normalised innovation squared) of each update the samples carry (each update once):
  y^T S^-1 y, with y the measured minus the expected vehicle speeds and S its predicted
  covariance, chi-square with m (the number of measured vehicles) degrees of freedom for a
  consistent filter. It needs no truth.

Each NEES and NIS summary (`consistency`) holds the number of samples K, the mean dimension,
the mean of the statistic and the two-sided 95 % band of that mean for a consistent filter:
the sum of K independent chi-square values of dimensions d_k is chi-square with sum d_k
degrees of freedom, so the mean lies in [chi2.ppf(0.025, D) / K, chi2.ppf(0.975, D) / K]
with probability 0.95 (D = sum d_k); `in_band` says whether it does; `share_in_band` is the
share of samples each within its own 95 % band; `per_dof_mean` the mean of NEES / d (1 for a
consistent filter). The density truth is a count of whole vehicles, the state the filter
estimates a continuum: a cell's true density jumps by 1 / 20 m = 0.05 veh/m with each
vehicle, so a consistent continuum filter is not expected to be consistent against it; the
speed NEES compares like with like.
"""

from __future__ import annotations

import bisect
import functools
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from hil.judge.metrics import round_metric
from hil.scenarios.metric_names import CONSISTENCY_KEYS, NEES_PARTS, horizon_key
from hil.sim.sumo import Truth
from rlrws.common.types import X_TL_M
from rlrws.messages.prediction import PREDICTION_HORIZONS_S, EstimateMessage, PredictionMessage

BAND = 0.95
"""The probability of the chi-square band of a NEES or NIS mean."""
MATCH_S = 0.051
"""A time is matched to the truth step within this (steps are 0.1 s apart)."""


@dataclass(frozen=True, slots=True)
class _Vehicle:
    x_m: float  # front bumper along the ego's route
    length_m: float
    speed_mps: float
    lane_id: str


@dataclass(frozen=True, slots=True)
class _Step:
    t_s: float
    lead_id: str | None
    ego_lane: str | None
    vehicles: dict[str, _Vehicle]


@dataclass
class TruthTrack:
    """SUMO's truth at every step, as much of it as the predictions are scored by: each
    vehicle on the ego's route (front bumper, length, speed, lane), the ego's lane and lead."""

    steps: list[_Step] = field(default_factory=list)
    _times: list[float] = field(default_factory=list)

    def add(self, truth: Truth) -> None:
        vehicles = {
            v.id: _Vehicle(v.x_m, v.length_m, v.speed_mps, v.lane_id)
            for v in truth.vehicles
            if v.x_m is not None
        }
        lead = truth.lead.id if truth.lead is not None else None
        ego_lane = truth.ego.lane_id if truth.ego is not None else None
        self.steps.append(_Step(truth.t_s, lead, ego_lane, vehicles))
        self._times.append(truth.t_s)

    def at(self, t_s: float) -> _Step | None:
        """The step nearest `t_s`, if within `MATCH_S`."""
        i = bisect.bisect_left(self._times, t_s)
        best = min(
            (j for j in (i - 1, i) if 0 <= j < len(self._times)),
            default=None,
            key=lambda j: abs(self._times[j] - t_s),
        )
        if best is None or abs(self._times[best] - t_s) > MATCH_S:
            return None
        return self.steps[best]


def normalised_square(error: np.ndarray, covariance: np.ndarray) -> float | None:
    """e^T P^-1 e (NEES for an estimation error, NIS for an innovation); None when P is
    singular or the value is not finite."""
    try:
        value = float(error @ np.linalg.solve(covariance, error))
    except np.linalg.LinAlgError:
        return None
    return value if math.isfinite(value) else None


@functools.cache
def chi2_band(dof: int) -> tuple[float, float]:
    """The central `BAND` of the chi-square distribution of `dof` degrees of freedom. Cached:
    a statistic's band is asked for every sample (a run's NEES and NIS, a few hundred), and
    scipy's `ppf` costs about 0.1 ms a call."""
    # imported here: scipy.stats costs more start-up than the rest of a run's rig (its bus
    # session imports this module for `TruthTrack`); the bands are a write-up's
    from scipy.stats import chi2

    tail = (1.0 - BAND) / 2.0
    return float(chi2.ppf(tail, dof)), float(chi2.ppf(1.0 - tail, dof))


def consistency(values: Sequence[float], dofs: Sequence[int]) -> dict[str, Any]:
    """The summary of K chi-square statistics of dimensions `dofs` (module docstring); the
    statistics None (and `samples` 0) without any. ValueError if the two differ in length or a
    dimension is below 1."""
    if len(values) != len(dofs):
        raise ValueError(f"{len(values)} statistics for {len(dofs)} dimensions")
    if any(d < 1 for d in dofs):
        raise ValueError(f"a chi-square dimension must be at least 1, got {min(dofs)}")
    k = len(values)
    if k == 0:
        return dict.fromkeys(CONSISTENCY_KEYS) | {"samples": 0}
    total = int(sum(dofs))
    band_low, band_high = chi2_band(total)
    low, high = band_low / k, band_high / k
    mean = float(np.mean(values))
    own = [chi2_band(d)[0] <= v <= chi2_band(d)[1] for v, d in zip(values, dofs, strict=True)]
    return {
        "samples": k,
        "dof_mean": round_metric(total / k),
        "mean": round_metric(mean),
        "band_low": round_metric(low),
        "band_high": round_metric(high),
        "in_band": bool(low <= mean <= high),
        "per_dof_mean": round_metric(
            float(np.mean([v / d for v, d in zip(values, dofs, strict=True)]))
        ),
        "share_in_band": round_metric(sum(own) / k),
    }


def lead_error_samples(
    predictions: Sequence[PredictionMessage], track: TruthTrack
) -> dict[float, list[tuple[float, float, float]]]:
    """By horizon (s), each scored lead prediction's (t0_s, |position error| m, |speed
    error| m/s), in the order of `predictions` (module docstring)."""
    out: dict[float, list[tuple[float, float, float]]] = {h: [] for h in PREDICTION_HORIZONS_S}
    for p in predictions:
        start = track.at(p.t0_s)
        if p.lead_x_m is None or p.lead_v_mps is None or start is None or start.lead_id is None:
            continue
        for h, x_m, v_mps in zip(p.horizons_s, p.lead_x_m, p.lead_v_mps, strict=True):
            then = track.at(p.t0_s + h)
            lead = then.vehicles.get(start.lead_id) if then is not None else None
            if lead is not None and h in out:
                rear_m = lead.x_m - lead.length_m
                out[h].append((p.t0_s, abs(x_m - rear_m), abs(v_mps - lead.speed_mps)))
    return out


def _lead_errors(
    predictions: Sequence[PredictionMessage], track: TruthTrack
) -> dict[str, dict[str, Any]]:
    return {
        horizon_key(h): _percentiles([s[1] for s in samples], [s[2] for s in samples])
        for h, samples in lead_error_samples(predictions, track).items()
    }


def _percentiles(dx: Sequence[float], dv: Sequence[float]) -> dict[str, Any]:
    def pct(values: Sequence[float], q: float) -> float | None:
        return round_metric(float(np.percentile(values, q))) if values else None

    return {
        "n": len(dx),
        "x_m_p50": pct(dx, 50),
        "x_m_p95": pct(dx, 95),
        "v_mps_p50": pct(dv, 50),
        "v_mps_p95": pct(dv, 95),
    }


def cell_truth(
    estimate: EstimateMessage, step: _Step
) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """The compared cells of an estimate (window indices of the cells wholly before the stop
    bar) with their true densities (veh/m) and mean speeds (m/s; NaN where empty), from the
    step's vehicles on the ego's lane; None if the ego is on no lane or no cell is before
    the bar."""
    if step.ego_lane is None:
        return None
    n, cell_m = estimate.n_cells, estimate.cell_m
    lower = estimate.first_edge_m + cell_m * np.arange(n)
    cells = np.flatnonzero(lower + cell_m <= X_TL_M + 1e-9)
    if cells.size == 0:
        return None
    counts = np.zeros(n)
    speed_sum = np.zeros(n)
    for v in step.vehicles.values():
        if v.lane_id != step.ego_lane or v.x_m >= X_TL_M:
            continue
        j = math.floor((v.x_m - estimate.first_edge_m) / cell_m)
        if 0 <= j < n:
            counts[j] += 1
            speed_sum[j] += v.speed_mps
    with np.errstate(invalid="ignore", divide="ignore"):
        speed = np.where(counts > 0, speed_sum / counts, np.nan)
    return cells, counts[cells] / cell_m, speed[cells]


def estimate_nees(estimate: EstimateMessage, step: _Step) -> dict[str, tuple[float, int]]:
    """The NEES (value, dimension) of one estimate against the step's truth, by part
    (`NEES_PARTS`: the parts with no component compared are left out)."""
    truth = cell_truth(estimate, step)
    if truth is None:
        return {}
    cells, rho_true, v_true = truth
    n = estimate.n_cells
    x = np.concatenate((estimate.density_veh_per_m, estimate.speed_mps))
    p = np.asarray(estimate.covariance())
    occupied = np.isfinite(v_true)
    density_idx, speed_idx = cells, n + cells[occupied]
    parts = {
        "density": (density_idx, rho_true),
        "speed": (speed_idx, v_true[occupied]),
        "joint": (
            np.concatenate((density_idx, speed_idx)),
            np.concatenate((rho_true, v_true[occupied])),
        ),
    }
    out: dict[str, tuple[float, int]] = {}
    for name, (idx, true) in parts.items():
        if idx.size == 0:
            continue
        value = normalised_square(x[idx] - true, p[np.ix_(idx, idx)])
        if value is not None:
            out[name] = (value, int(idx.size))
    return out


def _nees(predictions: Sequence[PredictionMessage], track: TruthTrack) -> dict[str, Any]:
    values: dict[str, tuple[list[float], list[int]]] = {part: ([], []) for part in NEES_PARTS}
    seen: set[float] = set()
    for p in predictions:
        est = p.estimate
        if est is None or est.t_s in seen:
            continue
        seen.add(est.t_s)
        step = track.at(est.t_s)
        if step is None:
            continue
        for part, (value, dof) in estimate_nees(est, step).items():
            values[part][0].append(value)
            values[part][1].append(dof)
    return {part: consistency(v, d) for part, (v, d) in values.items()}


def _nis(predictions: Sequence[PredictionMessage]) -> dict[str, Any]:
    values: list[float] = []
    dofs: list[int] = []
    seen: set[float] = set()
    for p in predictions:
        est = p.estimate
        if est is None or est.innovation is None or est.innovation_t_s is None:
            continue
        s = est.innovation_covariance()
        if s is None or est.innovation_t_s in seen or not est.innovation:
            continue
        seen.add(est.innovation_t_s)
        value = normalised_square(np.asarray(est.innovation), np.asarray(s))
        if value is not None:
            values.append(value)
            dofs.append(len(est.innovation))
    return consistency(values, dofs)


def prediction_quality(
    predictions: Sequence[PredictionMessage], track: TruthTrack
) -> dict[str, Any]:
    """The `prediction_quality` of metrics.json (module docstring): how many samples, the lead
    prediction error by horizon, NEES by part and NIS."""
    ordered = sorted(predictions, key=lambda p: p.t_s)
    return {
        "samples": len(ordered),
        "with_lead": sum(p.lead_x_m is not None for p in ordered),
        "with_estimate": sum(p.estimate is not None for p in ordered),
        "lead_error": _lead_errors(ordered, track),
        "nees": _nees(ordered, track),
        "nis": _nis(ordered),
    }
