"""The paper's vehicle-speed approximation y_i = alpha v_{j_adj+1} + (1 - alpha) v_{j_adj}.

The paper indexes cells from 1 and calls j_adj "the last cell the vehicle has passed", with
alpha = d_i/dx - j_adj. Read literally, a vehicle inside cell J (0-based here, J = floor(s)
for its position s in cells from the window start) has passed cell J - 1, alpha = s - J, and

    y = alpha v_J + (1 - alpha) v_{J-1},

so each cell's speed acts at its downstream edge. This matters at the signal: the red cell is
the cell ending at the stop bar, so the interpolated speed reaches 0 exactly at the bar and a
predicted trajectory stops there, not half a cell before it. Outside the window the nearest
edge value is used: v_{-1} is the upstream ghost cell (= v_0, the inflow boundary of
`pw_model`), and beyond the last edge the last cell's speed holds.
"""

from __future__ import annotations

import numpy as np

from rlrws.prediction.compiled import kernels

_KERNELS = kernels()


def interpolation_indices(
    s_cells: np.ndarray, n_cells: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Cells (j_lo = J-1, j_hi = J) and weight alpha on j_hi for positions in cell units."""
    s = np.minimum(np.maximum(s_cells, 0.0), float(n_cells))
    j = np.minimum(s.astype(np.intp), n_cells - 1)
    return np.maximum(j - 1, 0), j, s - j


def vehicle_speed(v_cells: np.ndarray, rows: np.ndarray, s_cells: np.ndarray) -> np.ndarray:
    """Interpolated speed of vehicles at `s_cells`, each read from row `rows` of v (M, N)."""
    v_cells = np.asarray(v_cells, dtype=float)
    rows = np.asarray(rows, dtype=np.intp)
    s_cells = np.asarray(s_cells, dtype=float)
    if v_cells.ndim != 2 or rows.shape != s_cells.shape or rows.ndim != 1:
        raise ValueError(
            f"need v (M, N) and rows, s of one shape (K,), got {v_cells.shape}, "
            f"{rows.shape}, {s_cells.shape}"
        )
    if rows.size and not (rows.min() >= 0 and rows.max() < v_cells.shape[0]):
        raise ValueError(f"rows {rows} are not rows of v with {v_cells.shape[0]} rows")
    out = np.empty(s_cells.shape)
    _KERNELS.speeds_into(v_cells, rows, s_cells, out)
    return out


def measurement_matrix(s_cells: np.ndarray, n_cells: int) -> np.ndarray:
    """H (len(s), 2N) mapping the state [rho_0..rho_{N-1}, v_0..v_{N-1}] to vehicle speeds."""
    lo, hi, alpha = interpolation_indices(s_cells, n_cells)
    h = np.zeros((s_cells.shape[0], 2 * n_cells))
    rows = np.arange(s_cells.shape[0])
    np.add.at(h, (rows, n_cells + lo), 1.0 - alpha)
    np.add.at(h, (rows, n_cells + hi), alpha)
    return h
