"""The warner's `P/warner/prediction` sample: what it believed when it made a warning.

Published beside each warning (`P/warner/warning`) of a warner whose core predicts the traffic
(the proposed warner): the prediction the warning planned against, sampled at the horizons
of `PREDICTION_HORIZONS_S` (the ego's and the lead's predicted position and speed, the lead's
position sigma), and what the traffic filter believed when it made that prediction (its state
over the window's cells with the full covariance, and the innovation of its last update). A
warner without a prediction (the baseline, a command under test) publishes none; nobody
drives by it: the rig scores it against SUMO's truth (`hil.judge.prediction_quality`) and the
recorder records it.

Positions are metres along the ego's approach from its stop bar (negative before it), the
lead's its rear bumper (the radar's range from the ego); times are seconds on the warner's
clock.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from typing import Any

import numpy as np
from msgspec.structs import replace

from rlrws.common.types import FilterEstimate, TrafficPrediction
from rlrws.messages.base import BusMessage, Finite

PREDICTION_HORIZONS_S = (1.0, 2.0, 5.0, 10.0)
"""The look-ahead times (s after the prediction's `t0_s`) a prediction sample carries."""

Floats = tuple[Finite, ...]


SIGNIFICANT_DIGITS = 9
"""A covariance entry's precision in the sample (relative 5e-10: far below anything a NEES
or NIS computed from it can show), which keeps the paper's 52-state covariance (1378 entries
of its upper triangle) near 20 kB."""


def _floats(values: Iterable[Any]) -> Floats:
    return tuple(float(v) for v in values)


_DIGITS = f"%.{SIGNIFICANT_DIGITS}g "


def _upper(matrix: Any) -> Floats:
    """The upper triangle of a square matrix, row by row, to `SIGNIFICANT_DIGITS`.

    Each entry is `float(format(v, ".9g"))`; the 1378 entries of the paper's covariance are
    formatted by one `%` of a repeated format, which costs half of formatting them one by
    one (this runs for every warning)."""
    square = np.asarray(matrix, dtype=float)
    entries = square[np.triu_indices(square.shape[0])].tolist()
    return tuple(map(float, (_DIGITS * len(entries) % tuple(entries)).split()))


def packed_size(dim: int) -> int:
    """The number of entries of a `dim` x `dim` matrix's packed upper triangle."""
    return dim * (dim + 1) // 2


def unpack(upper: Sequence[float], dim: int) -> list[list[float]]:
    """The symmetric `dim` x `dim` matrix of its packed upper triangle (as `_upper` packs
    it); ValueError if the length does not fit."""
    if len(upper) != packed_size(dim):
        raise ValueError(f"{len(upper)} entries are not the upper triangle of {dim} x {dim}")
    out = [[0.0] * dim for _ in range(dim)]
    k = 0
    for i in range(dim):
        for j in range(i, dim):
            out[i][j] = out[j][i] = float(upper[k])
            k += 1
    return out


class EstimateMessage(BusMessage, frozen=True, kw_only=True):
    """The filter's belief at `t_s` (`rlrws.common.types.FilterEstimate`): x = [densities of
    the N cells (veh/m), speeds of the N cells (m/s)], cell j covering [first_edge_m + j
    cell_m, first_edge_m + (j + 1) cell_m), and x's covariance as its packed upper triangle
    (`covariance_upper`: row 0 from column 0, row 1 from column 1, ...; `covariance()` unpacks
    it); the last update's innovation (m/s, one per measured vehicle) and its covariance S,
    packed the same way, at `innovation_t_s` (None: no update since the filter started).
    Covariance entries carry `SIGNIFICANT_DIGITS`."""

    t_s: Finite
    first_edge_m: Finite
    cell_m: Finite
    density_veh_per_m: Floats
    speed_mps: Floats
    covariance_upper: Floats
    innovation_t_s: Finite | None = None
    innovation: Floats | None = None
    innovation_covariance_upper: Floats | None = None

    def __post_init__(self) -> None:
        n = len(self.density_veh_per_m)
        if len(self.speed_mps) != n or len(self.covariance_upper) != packed_size(2 * n):
            raise ValueError(
                f"{n} densities need {n} speeds and the {packed_size(2 * n)} entries of a "
                f"{2 * n} x {2 * n} covariance's upper triangle, got {len(self.speed_mps)} "
                f"speeds and {len(self.covariance_upper)} entries"
            )
        m = len(self.innovation or ())
        if len(self.innovation_covariance_upper or ()) != packed_size(m):
            raise ValueError(
                f"an innovation of {m} needs the {packed_size(m)} entries of its covariance's "
                "upper triangle"
            )

    @property
    def n_cells(self) -> int:
        return len(self.density_veh_per_m)

    def covariance(self) -> list[list[float]]:
        """The state's covariance, 2 N x 2 N."""
        return unpack(self.covariance_upper, 2 * self.n_cells)

    def innovation_covariance(self) -> list[list[float]] | None:
        """The innovation's covariance S, m x m (None without an innovation)."""
        if self.innovation is None or self.innovation_covariance_upper is None:
            return None
        return unpack(self.innovation_covariance_upper, len(self.innovation))

    @classmethod
    def of(cls, estimate: FilterEstimate) -> EstimateMessage:
        """The sample of a core's estimate (its own values: not re-validated)."""
        inn, s = estimate.innovation, estimate.innovation_covariance
        return cls(
            t_s=float(estimate.t_s),
            first_edge_m=float(estimate.first_edge_m),
            cell_m=float(estimate.cell_m),
            density_veh_per_m=_floats(estimate.density_veh_per_m),
            speed_mps=_floats(estimate.speed_mps),
            covariance_upper=_upper(estimate.covariance),
            innovation_t_s=estimate.innovation_t_s if inn is not None else None,
            innovation=_floats(inn) if inn is not None else None,
            innovation_covariance_upper=_upper(s) if s is not None else None,
        )


class PredictionMessage(BusMessage, frozen=True, kw_only=True):
    """One warning cycle's belief: the prediction made at `t0_s` that the warning at `t_s`
    planned against, at `horizons_s` after `t0_s` (each sequence one value per horizon; the
    lead's None when the warner had no lead), and the filter's estimate behind it."""

    t_s: Finite
    t0_s: Finite
    horizons_s: Floats
    ego_x_m: Floats
    ego_v_mps: Floats
    lead_x_m: Floats | None = None
    lead_v_mps: Floats | None = None
    lead_x_std_m: Floats | None = None
    estimate: EstimateMessage | None = None

    def __post_init__(self) -> None:
        n = len(self.horizons_s)
        for name in ("ego_x_m", "ego_v_mps", "lead_x_m", "lead_v_mps", "lead_x_std_m"):
            values = getattr(self, name)
            if values is not None and len(values) != n:
                raise ValueError(f"{name} has {len(values)} values for {n} horizons")

    @classmethod
    def of(
        cls,
        t_s: float,
        prediction: TrafficPrediction,
        estimate: FilterEstimate | None,
        horizons_s: Sequence[float] = PREDICTION_HORIZONS_S,
    ) -> PredictionMessage:
        """The sample of a warning at `t_s` and the prediction and estimate it used, at the
        horizons the prediction reaches."""
        n = prediction.ego_x_m.shape[0]
        steps = [(h, round(h / prediction.dt_s)) for h in horizons_s]
        steps = [(h, k) for h, k in steps if 0 <= k < n]
        ks = [k for _, k in steps]

        def at(values: Any) -> Floats | None:
            return None if values is None else _floats(values[k] for k in ks)

        has_lead = prediction.lead_x_m is not None
        return cls(
            t_s=float(t_s),
            t0_s=float(prediction.t0_s),
            horizons_s=_floats(h for h, _ in steps),
            ego_x_m=at(prediction.ego_x_m),
            ego_v_mps=at(prediction.ego_v_mps),
            lead_x_m=at(prediction.lead_x_m),
            lead_v_mps=at(prediction.lead_v_mps) if has_lead else None,
            lead_x_std_m=at(prediction.lead_x_std_m) if has_lead else None,
            estimate=EstimateMessage.of(estimate) if estimate is not None else None,
        )

    def to_json_bytes(self) -> bytes:
        """Compact JSON; a sample holding a number that is not finite leaves its estimate out
        (JSON has no NaN) and, if the prediction itself has one, raises ValueError."""
        if self.estimate is not None and not _finite(self.estimate):
            return replace(self, estimate=None).to_json_bytes()
        if not _finite(self):
            raise ValueError(
                f"the prediction sample at t_s={self.t_s} has a value that is not finite"
            )
        return super().to_json_bytes()


def _finite(message: BusMessage) -> bool:
    """Every number of the message's own fields (not a nested message's) is finite."""
    for name in message.__struct_fields__:
        value = getattr(message, name)
        if isinstance(value, float) and not math.isfinite(value):
            return False
        if isinstance(value, tuple) and not all(map(math.isfinite, value)):
            return False
    return True
