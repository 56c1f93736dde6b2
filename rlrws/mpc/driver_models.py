"""Driver models a = f(u, x, v): how a driver turns a warning value into acceleration.

Each model is written once with plain arithmetic so the same function runs on floats and
NumPy arrays (the advised acceleration, the fallbacks) and on CasADi symbols (the
MPC). `is_linear` tells the MPC whether the problem is a QP (linear in u, x, v with constant
coefficients); nonlinear models need the IPOPT path.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

DriverFn = Callable[[Any, Any, Any], Any]

LINEAR_GAIN = 1.0 / 20.0
"""The paper's preliminary model a = -u/20 (Section 3.2.2)."""

PROXIMITY_FAR_SHARE = 0.6
PROXIMITY_SCALE_M = 100.0


def linear_accel(u: Any, x_m: Any, v_mps: Any) -> Any:
    """a = -u/20: full-scale warning 100 asks for 5 m/s^2 of braking."""
    return -u * LINEAR_GAIN


def proximity_accel(u: Any, x_m: Any, v_mps: Any) -> Any:
    """A nonlinear driver who brakes less for the same warning far from the bar (Section 3.2.2).

    The response is the linear model's at the bar and falls smoothly to 60 % of it at a few
    hundred metres: a = -(u/20) * (0.6 + 0.4 / (1 + (x/100 m)^2)).
    """
    share = PROXIMITY_FAR_SHARE + (1.0 - PROXIMITY_FAR_SHARE) / (
        1.0 + (x_m / PROXIMITY_SCALE_M) ** 2
    )
    return -u * LINEAR_GAIN * share


@dataclass(frozen=True, slots=True)
class DriverModel:
    name: str
    accel: DriverFn
    is_linear: bool


DRIVER_MODELS: dict[str, DriverModel] = {
    "linear": DriverModel("linear", linear_accel, is_linear=True),
    "proximity": DriverModel("proximity", proximity_accel, is_linear=False),
}


def driver_model(name: str) -> DriverModel:
    """The registered model called `name`; ValueError naming the known ones otherwise."""
    try:
        return DRIVER_MODELS[name]
    except KeyError:
        known = ", ".join(sorted(DRIVER_MODELS))
        raise ValueError(f"unknown driver model {name!r}; known: {known}") from None


def warning_for_accel(
    model: DriverModel, accel_mps2: float, x_m: float, v_mps: float, u_min: float, u_max: float
) -> float:
    """The warning value in [u_min, u_max] that makes `model` produce `accel_mps2` here.

    Bisection, since every model brakes harder for a larger warning (monotone in u); clipped
    to the range when the acceleration is out of reach. Used for fallbacks.
    """
    lo, hi = u_min, u_max
    if model.accel(lo, x_m, v_mps) <= accel_mps2:
        return lo
    if model.accel(hi, x_m, v_mps) >= accel_mps2:
        return hi
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if model.accel(mid, x_m, v_mps) > accel_mps2:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)
