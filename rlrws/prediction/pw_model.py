"""Discretised second-order Payne-Whitham (PW) model with a red-light cell (paper Appendix A).

Cells are indexed j = 0..N-1 in the driving direction (j = 0 is the upstream end).
One call of `pw_step` advances every cell of every leading-axis entry (for instance every
sigma point of the UKF) by one time step with a fixed number of NumPy operations:

    rho_j(k+1) = rho_j - dt/dx [rho_j v_j - rho_{j-1} v_{j-1}]
    v_j(k+1)   = v_j - dt/dx v_j [v_j - v_{j-1}] + dt [V_e(rho_j) - v_j] / tau
                 - dt/dx c0^2 [rho_{j+1} - rho_j] / (rho_j + epsilon)
    v_sc(k+1)  = 0 while the signal is red

with the triangular fundamental diagram V_e (free-flow branch v0 up to the critical density
rho_c = rho_jam / (v0/c + 1), congested branch c (rho_jam/rho - 1) above it).

Boundaries: the upstream ghost cell j = -1 repeats cell 0 (inflow at the state of the first
cell, so cell 0 passes on what it receives), and the downstream ghost cell j = N repeats the
last cell (free outflow: no pressure from beyond the window, and the last cell's own flux
leaves the window).

Physical range: the new speeds are clipped to [0, v0]. The paper's speed equation yields
negative speeds behind a jam (the pressure term is large there), and a negative speed would
make the upwind flux run backwards. With 0 <= v <= v0 and v0 dt/dx < 1 (0.12 with the paper's
numbers) every new density is a non-negative combination of old ones, so densities stay
non-negative and the total number of vehicles changes only by the boundary fluxes (the
conservation the tests check). Densities are not clipped here, because that would create or
destroy vehicles; the estimator keeps its state in [0, rho_jam] (see `ukf.py`).
The equilibrium speed is evaluated on density clipped to [0, rho_jam], so V_e is in [0, v0].
"""

from __future__ import annotations

import numpy as np

from rlrws.params import TrafficParams


def critical_density(params: TrafficParams) -> float:
    """rho_c = rho_jam / (v0/c + 1): where the free-flow and congested branches meet."""
    return params.rho_jam_veh_per_m / (params.v0_mps / params.c_mps + 1.0)


def equilibrium_speed(rho: np.ndarray | float, params: TrafficParams) -> np.ndarray:
    """Triangular fundamental diagram V_e(rho) in m/s, element-wise.

    v0 for 0 <= rho <= rho_c, c (rho_jam/rho - 1) above; density outside [0, rho_jam] is
    clipped first, so the result is always in [0, v0] (0 at and beyond jam density).
    """
    rho_jam = params.rho_jam_veh_per_m
    r = np.clip(rho, 0.0, rho_jam)
    congested = params.c_mps * (rho_jam / np.maximum(r, critical_density(params)) - 1.0)
    return np.minimum(congested, params.v0_mps)


def pw_step(
    rho: np.ndarray,
    v: np.ndarray,
    red_cell: int | None,
    params: TrafficParams,
    dt_s: float,
    dx_m: float,
) -> tuple[np.ndarray, np.ndarray]:
    """Advance densities (veh/m) and speeds (m/s) of shape (..., N) by one step of dt_s.

    `red_cell` is the index of the cell whose speed is forced to 0 (the signal is red during
    this step), or None. Returns new arrays; the inputs are not modified.
    """
    r = dt_s / dx_m
    k = dt_s / params.tau_s
    rho_jam = params.rho_jam_veh_per_m
    # density: upwind flux difference; cell 0 receives its own flux (ghost cell = cell 0)
    q = rho * v
    rho_new = np.copy(rho)  # order "K": F-ordered batches stay F-ordered (faster slicing)
    rho_new[..., 1:] -= r * (q[..., 1:] - q[..., :-1])
    # speed: relaxation towards V_e = c rho_jam / rho - c (rho clipped to [rho_c, rho_jam])
    v_new = (k * params.c_mps * rho_jam) / np.minimum(
        np.maximum(rho, critical_density(params)), rho_jam
    )
    v_new += (1.0 - k) * v - k * params.c_mps
    # convection (v_{-1} = v_0, so none in cell 0)
    v_new[..., 1:] -= r * v[..., 1:] * (v[..., 1:] - v[..., :-1])
    # traffic pressure (rho_N = rho_{N-1}, so none in the last cell)
    v_new[..., :-1] -= (
        (r * params.c0_mps**2)
        * (rho[..., 1:] - rho[..., :-1])
        / (rho[..., :-1] + params.epsilon_veh_per_m)
    )
    np.maximum(v_new, 0.0, out=v_new)
    np.minimum(v_new, params.v0_mps, out=v_new)
    if red_cell is not None:
        v_new[..., red_cell] = 0.0
    return rho_new, v_new
