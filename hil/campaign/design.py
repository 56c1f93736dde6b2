"""Designs: which combinations of factor values a campaign runs.

`grid` takes every combination of the listed and ranged values. `random` draws each factor
independently; `lhs` is a Latin hypercube (scipy.stats.qmc): every factor's range is cut into
`count` equal strata and each stratum is used once. Both are seeded, so a campaign file plans
the same points every time. A list or range factor maps a unit draw onto its values; a
distribution maps it through its inverse CDF.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping
from statistics import NormalDist

import numpy as np

from hil.campaign.model import Design, Distribution, Factor, Range, Scalar

Assignment = dict[str, Scalar]
"""One point's factor values, by dotted path."""


def factor_values(factor: Factor) -> list[Scalar] | None:
    """The finite values of a list or range factor; None for a distribution."""
    if isinstance(factor, Range):
        return list(factor.values())
    if isinstance(factor, Distribution):
        return None
    return list(factor)


def _from_unit(factor: Factor, u: float) -> Scalar:
    """The value at quantile `u` in [0, 1) of a factor."""
    values = factor_values(factor)
    if values is not None:
        return values[min(int(u * len(values)), len(values) - 1)]
    assert isinstance(factor, Distribution)
    match factor.distribution:
        case "uniform":
            x = factor.low + u * (factor.high - factor.low)  # type: ignore[operator]
        case "loguniform":
            lo, hi = math.log(factor.low), math.log(factor.high)  # type: ignore[arg-type]
            x = math.exp(lo + u * (hi - lo))
        case _:
            x = NormalDist(factor.mean, factor.std).inv_cdf(min(max(u, 1e-12), 1 - 1e-12))  # type: ignore[arg-type]
    return int(round(x)) if factor.integer else round(x, 9)


def plan_design(design: Design, factors: Mapping[str, Factor]) -> list[Assignment]:
    """The design's assignments, in a fixed order (one empty assignment without factors)."""
    paths = list(factors)
    if design.kind == "grid":
        columns = [factor_values(factors[p]) for p in paths]
        return [dict(zip(paths, combo, strict=True)) for combo in itertools.product(*columns)]  # type: ignore[arg-type]
    count = design.count or 0
    if not paths:
        return [{}]
    if design.kind == "random":
        units = np.random.default_rng(design.seed).random((count, len(paths)))
    else:
        from scipy.stats import qmc

        units = qmc.LatinHypercube(d=len(paths), seed=design.seed).random(count)
    return [
        {p: _from_unit(factors[p], float(u)) for p, u in zip(paths, row, strict=True)}
        for row in units
    ]
