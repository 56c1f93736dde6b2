"""The inner loop of the 10 s look-ahead, compiled: PW steps of the rows and the vehicles on them.

`TrafficPredictor.predict` runs, every 0.2 s, `lag` catch-up steps and then 100 look-ahead
steps of the estimator's transition (`ukf.advance`: one PW step, density capped at jam) on a
(rows, N) batch, and drives the ego and lead through each step's speeds (x += dt v,
v = interpolated cell speed, `interpolation`). As a Python loop that is about 300 NumPy calls
on a few dozen numbers each, about 1 ms of call overhead per prediction on the warner's
critical path; here it is one call of compiled code built from the same two kernels
(`pw_model.pw_kernel`, `interpolation.speeds_into`) with the cap written the way
`np.minimum` does it, so the trajectories are equal to the last bit.
"""

from __future__ import annotations

import numba
import numpy as np

from rlrws.common.params import TrafficParams
from rlrws.prediction.interpolation import speeds_into
from rlrws.prediction.pw_model import KernelConstants, kernel_constants, pw_kernel


def rollout(
    rho: np.ndarray,
    v: np.ndarray,
    red_cells: np.ndarray,
    lag: int,
    veh_rows: np.ndarray,
    veh_s: np.ndarray,
    veh_v_mps: np.ndarray,
    params: TrafficParams,
    dt_s: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Densities and speeds of the rows (H + 1, M, N) and vehicle positions (in cells) and
    speeds (H + 1, K) at the look-ahead's steps 0..H, H = len(red_cells) - lag.

    The first `lag` steps bring the rows from the filter's time to now and are not returned.
    `red_cells[k]` is the red cell of step k (-1: none); vehicle i is on row `veh_rows[i]`.
    """
    rho = np.ascontiguousarray(rho, dtype=float)
    v = np.ascontiguousarray(v, dtype=float)
    red_cells = np.asarray(red_cells, dtype=np.int64)
    veh_rows = np.asarray(veh_rows, dtype=np.intp)
    veh_s = np.asarray(veh_s, dtype=float)
    veh_v_mps = np.asarray(veh_v_mps, dtype=float)
    horizon = red_cells.shape[0] - lag
    m, n = rho.shape
    if v.shape != (m, n) or veh_s.shape != veh_rows.shape or veh_v_mps.shape != veh_rows.shape:
        raise ValueError("rollout: rho and v must be (M, N), the vehicle arrays of one shape")
    if lag < 0 or horizon < 0:
        raise ValueError(f"rollout: lag {lag} and {red_cells.shape[0]} red cells")
    if np.any((veh_rows < 0) | (veh_rows >= m)):  # the compiled loop checks no bounds
        raise ValueError(f"rollout: vehicle rows {veh_rows} are not rows of {m}")
    if np.any((red_cells < -1) | (red_cells >= n)):
        raise ValueError(f"rollout: red cells {red_cells} are not cells of a window of {n}")
    traj_rho = np.empty((horizon + 1, m, n))
    traj_v = np.empty_like(traj_rho)
    traj_s = np.empty((horizon + 1, veh_rows.shape[0]))
    traj_spd = np.empty_like(traj_s)
    _rollout_kernel(
        rho,
        v,
        red_cells,
        lag,
        veh_rows,
        veh_s,
        veh_v_mps,
        dt_s / params.cell_m,
        kernel_constants(params, dt_s, params.cell_m),
        traj_rho,
        traj_v,
        traj_s,
        traj_spd,
    )
    return traj_rho, traj_v, traj_s, traj_spd


@numba.njit(cache=True)
def _rollout_kernel(
    rho: np.ndarray,
    v: np.ndarray,
    red_cells: np.ndarray,
    lag: int,
    veh_rows: np.ndarray,
    veh_s: np.ndarray,
    veh_v: np.ndarray,
    dt_cells: float,
    constants: KernelConstants,
    traj_rho: np.ndarray,
    traj_v: np.ndarray,
    traj_s: np.ndarray,
    traj_spd: np.ndarray,
) -> None:
    cur_rho, cur_v = rho.copy(), v.copy()
    new_rho, new_v = np.empty_like(cur_rho), np.empty_like(cur_v)
    for k in range(lag):
        _advance(cur_rho, cur_v, red_cells[k], constants, new_rho, new_v)
        cur_rho, new_rho, cur_v, new_v = new_rho, cur_rho, new_v, cur_v
    s, spd = veh_s.copy(), veh_v.copy()
    traj_rho[0], traj_v[0], traj_s[0], traj_spd[0] = cur_rho, cur_v, s, spd
    for h in range(1, traj_rho.shape[0]):
        _advance(cur_rho, cur_v, red_cells[lag + h - 1], constants, new_rho, new_v)
        cur_rho, new_rho, cur_v, new_v = new_rho, cur_rho, new_v, cur_v
        s = s + dt_cells * spd
        speeds_into(cur_v, veh_rows, s, spd)
        traj_rho[h], traj_v[h], traj_s[h], traj_spd[h] = cur_rho, cur_v, s, spd


@numba.njit(cache=True)
def _advance(
    rho: np.ndarray,
    v: np.ndarray,
    red: int,
    constants: KernelConstants,
    out_rho: np.ndarray,
    out_v: np.ndarray,
) -> None:
    """`ukf.advance` into `out_*`: one PW step, then density capped at jam as `np.minimum`
    does it (a NaN stays NaN)."""
    r, relax_num, keep, kc, rho_c, rho_jam, pressure, eps, v0 = constants
    pw_kernel(
        rho, v, red, r, relax_num, keep, kc, rho_c, rho_jam, pressure, eps, v0, out_rho, out_v
    )
    for i in range(out_rho.shape[0]):
        for j in range(out_rho.shape[1]):
            if out_rho[i, j] > rho_jam:
                out_rho[i, j] = rho_jam
