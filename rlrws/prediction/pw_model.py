"""Discretised second-order Payne-Whitham (PW) model with a red-light cell (paper Appendix A).

Cells are indexed j = 0..N-1 in the driving direction (j = 0 is the upstream end).
One call of `pw_step` advances every cell of every leading-axis entry (for instance every
sigma point of the UKF) by one time step, in one compiled loop (`kernels.pw_kernel`):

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

from rlrws.common.params import TrafficParams
from rlrws.prediction.compiled import kernels

_KERNELS = kernels()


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
    rho = np.asarray(rho, dtype=float)
    v = np.asarray(v, dtype=float)
    if rho.shape != v.shape or rho.ndim == 0:
        raise ValueError(f"rho and v must have one shape (..., N), got {rho.shape}, {v.shape}")
    n = rho.shape[-1]
    if red_cell is not None and not 0 <= red_cell < n:
        raise ValueError(f"red_cell {red_cell} is not a cell of a window of {n}")
    red = -1 if red_cell is None else int(red_cell)
    if rho.ndim == 2:  # a batch of rows (the estimator's, Fortran-ordered): kept as it is
        rows_rho, rows_v = rho, v
        rho_new, v_new = np.empty_like(rho), np.empty_like(v)
        out_rho, out_v = rho_new, v_new
    else:  # one row, or more leading axes: rows of a C-ordered copy, results reshaped back
        rows_rho = np.ascontiguousarray(rho).reshape(-1, n)
        rows_v = np.ascontiguousarray(v).reshape(-1, n)
        out_rho, out_v = np.empty_like(rows_rho), np.empty_like(rows_v)
        rho_new, v_new = out_rho.reshape(rho.shape), out_v.reshape(v.shape)
    _KERNELS.pw_kernel(rows_rho, rows_v, red, *kernel_constants(params, dt_s, dx_m), out_rho, out_v)
    return rho_new, v_new


KernelConstants = tuple[float, float, float, float, float, float, float, float, float]
"""r, relax_num, keep, kc, rho_c, rho_jam, pressure, eps, v0: the arguments of
`kernels.pw_kernel` between the red cell and the outputs."""


def kernel_constants(params: TrafficParams, dt_s: float, dx_m: float) -> KernelConstants:
    """The step's constants as `pw_kernel` takes them (see its docstring)."""
    r = dt_s / dx_m
    k = dt_s / params.tau_s
    rho_jam = params.rho_jam_veh_per_m
    return (
        r,
        k * params.c_mps * rho_jam,
        1.0 - k,
        k * params.c_mps,
        critical_density(params),
        rho_jam,
        r * params.c0_mps**2,
        params.epsilon_veh_per_m,
        params.v0_mps,
    )
