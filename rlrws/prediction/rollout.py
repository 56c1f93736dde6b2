"""The inner loop of the 10 s look-ahead, compiled: PW steps of the rows and the vehicles on them.

`TrafficPredictor.predict` runs, every 0.2 s, `lag` catch-up steps and then 100 look-ahead
steps of the estimator's transition (`ukf.advance`: one PW step, density capped at jam) on a
(rows, N) batch, and drives the ego and lead through each step's speeds (x += dt v,
v = interpolated cell speed, `interpolation`). As a Python loop that is about 300 NumPy calls
on a few dozen numbers each, about 1 ms of call overhead per prediction on the warner's
critical path; here it is one call of compiled code built from the same two kernels
(`kernels.rollout_kernel` on `kernels.pw_kernel` and `kernels.speeds_into`) with the cap
written the way `np.minimum` does it, so the trajectories are equal to the last bit.
"""

from __future__ import annotations

import numpy as np

from rlrws.common.params import TrafficParams
from rlrws.prediction.compiled import kernels
from rlrws.prediction.pw_model import kernel_constants

_KERNELS = kernels()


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
    _KERNELS.rollout_kernel(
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
