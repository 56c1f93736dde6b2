"""The reference speed v_ref of the MPC objective (Section 3.2.1).

On green v_ref is the free-flow speed. When the ego has to stop for a red, v_ref falls to
zero before the stop bar: it is a sigmoid blend of the free-flow speed and a stopping speed
sqrt(2 b (x_stop - x)). The stopping branch is what lets a 10 s horizon brake smoothly for a
bar 20 s away: a pure logistic in position brakes at most at 4/27 v0^2 / width, so a logistic
that starts at v0 250 m out and is near zero at the bar peaks well above the ~1.2 m/s^2 a
uniform stop needs. Here b is the larger of a comfortable reference deceleration and the
deceleration a uniform stop from the current state needs, so the profile always starts at
the ego's state when it is late and never asks for more than needed when it is early. The
sigmoid smooths the onset of braking of an early ego (cruise, then brake); for a late ego the
stopping branch starts at its own state and a blend would only make it lag, so v_ref is the
sharp minimum there.

On red the reference also never rises above the ego's current speed: the paper's v_ref
"gradually drops to zero", and an ego already slower than the stopping profile (it braked
for a queue or a lead, or it is standing behind one) would otherwise be asked to speed up
towards the bar on red, u = -20 at standstill behind a queue the warner cannot see.

v_ref is a parameter of the MPC, evaluated per step along the reference trajectory (the
ego following v_ref from its current position), so the objective stays quadratic.
"""

from __future__ import annotations

import math

import numpy as np


def sigmoid(z: float) -> float:
    return 0.5 * (1.0 + math.tanh(0.5 * z))


def stopping_decel_mps2(
    x0_m: float, v0_mps: float, stop_x_m: float, ref_decel_mps2: float
) -> float:
    """Deceleration of the stopping branch: comfortable, or what a uniform stop needs."""
    room_m = max(stop_x_m - x0_m, 1e-3)
    return max(ref_decel_mps2, v0_mps**2 / (2.0 * room_m))


def stop_speed_mps(
    x_m: float, stop_x_m: float, decel_mps2: float, v_free_mps: float, blend_mps: float
) -> float:
    """v_ref(x) on red: free-flow speed blended by a sigmoid into the stopping speed.

    blend_mps = 0 gives the sharp min(v_free, v_stop) (used when the ego is already on the
    stopping branch, where a blend would only lag behind it).
    """
    v_stop = math.sqrt(2.0 * decel_mps2 * max(stop_x_m - x_m, 0.0))
    if blend_mps <= 0.0:
        return min(v_free_mps, v_stop)
    share_stop = sigmoid((v_free_mps - v_stop) / blend_mps)
    return min(v_free_mps, (1.0 - share_stop) * v_free_mps + share_stop * v_stop)


def reference_trajectory(
    x0_m: float,
    v0_mps: float,
    n_steps: int,
    dt_s: float,
    v_free_mps: float,
    stop: tuple[float, float, float] | None,
) -> tuple[np.ndarray, np.ndarray]:
    """Positions and v_ref at steps 1..n (arrays of n) for an ego following v_ref from x0.

    `stop` is None on green (v_ref = free-flow speed), else (stop_x_m, ref_decel_mps2,
    blend_mps) for the red profile.
    """
    if stop is None:
        x_ref = x0_m + dt_s * v_free_mps * np.arange(1, n_steps + 1)
        return x_ref, np.full(n_steps, v_free_mps)
    stop_x_m, ref_decel_mps2, blend_mps = stop
    decel = stopping_decel_mps2(x0_m, v0_mps, stop_x_m, ref_decel_mps2)
    if decel > ref_decel_mps2:  # late: the stopping branch starts at the ego's own state
        blend_mps = 0.0
    v_top = min(v_free_mps, max(v0_mps, 0.0))
    x_ref = np.empty(n_steps)
    v_ref = np.empty(n_steps)
    x = x0_m
    v = min(v_top, stop_speed_mps(x, stop_x_m, decel, v_free_mps, blend_mps))
    for k in range(n_steps):
        x = max(x, min(x + dt_s * v, stop_x_m))
        v = min(v_top, stop_speed_mps(x, stop_x_m, decel, v_free_mps, blend_mps))
        x_ref[k] = x
        v_ref[k] = v
    return x_ref, v_ref
