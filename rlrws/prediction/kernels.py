# cython: boundscheck=False, wraparound=False, initializedcheck=False, cdivision=True
"""The warner's compiled loops: a PW step of rows of cells, the interpolated speeds of vehicles
on them, and the 10 s look-ahead built from the two.

This file is Cython in its pure-Python mode: the annotations (`cython.double[:, :]`, typed
locals) make it C when `python -m rlrws.prediction.kernels_build` (run by `make compiled`)
builds it as the extension `rlrws.prediction._kernels`, and it runs as it is, as Python, where
that is not built (`rlrws.prediction.compiled`). Each cell's arithmetic is in the order of
the NumPy formulation it replaced, min and max keep Python's rule (the first argument unless a
later one is greater: a NaN in front stays), a division by zero gives IEEE's inf or NaN as
NumPy's floats do (the callers never divide by zero: densities are kept at or above 0), and
the build contracts no multiply-add (`rlrws.common.cython_build`): the compiled and the Python
kernels give the same floats to the last bit (a property test).

The compiled module checks no index (the directives above): the callers check the red cell
and the vehicles' rows (`pw_model.pw_step`, `rollout.rollout`, `interpolation.vehicle_speed`).

Why compiled: as NumPy, one PW step of the look-ahead is 18 calls on 3 x 26 numbers (about
15 us, nearly all call overhead), and a prediction is 100 of them; compiled, a step is under
1 us and a prediction one call.
"""

import cython
import numpy as np


@cython.ccall
def pw_kernel(
    rho: cython.double[:, :],
    v: cython.double[:, :],
    red: cython.Py_ssize_t,
    r: cython.double,
    relax_num: cython.double,
    keep: cython.double,
    kc: cython.double,
    rho_c: cython.double,
    rho_jam: cython.double,
    pressure: cython.double,
    eps: cython.double,
    v0: cython.double,
    out_rho: cython.double[:, :],
    out_v: cython.double[:, :],
) -> None:
    """One PW step of every row (`rlrws.prediction.pw_model`'s equations): relax_num = k c
    rho_jam, keep = 1 - k, kc = k c, pressure = r c0^2, with r = dt/dx and k = dt/tau; the
    speed of cell `red` is 0 (-1: no red cell)."""
    i: cython.Py_ssize_t
    j: cython.Py_ssize_t
    rho_j: cython.double
    v_j: cython.double
    new_rho: cython.double
    new_v: cython.double
    m: cython.Py_ssize_t = rho.shape[0]
    n: cython.Py_ssize_t = rho.shape[1]
    for i in range(m):
        for j in range(n):
            rho_j = rho[i, j]
            v_j = v[i, j]
            new_rho = rho_j
            new_v = relax_num / min(max(rho_j, rho_c), rho_jam)  # relaxation towards V_e
            new_v += keep * v_j - kc
            if j > 0:  # upwind flux and convection (ghost cell -1 = cell 0: none in cell 0)
                new_rho -= r * (rho_j * v_j - rho[i, j - 1] * v[i, j - 1])
                new_v -= r * v_j * (v_j - v[i, j - 1])
            if j < n - 1:  # traffic pressure (ghost cell N = cell N-1: none in the last)
                new_v -= pressure * (rho[i, j + 1] - rho_j) / (rho_j + eps)
            out_rho[i, j] = new_rho
            out_v[i, j] = min(max(new_v, 0.0), v0)
        if red >= 0:
            out_v[i, red] = 0.0


@cython.ccall
def speeds_into(
    v_cells: cython.double[:, :],
    rows: cython.Py_ssize_t[:],
    s_cells: cython.double[:],
    out: cython.double[:],
) -> None:
    """The interpolated speed of vehicle i at `s_cells[i]` on row `rows[i]` of `v_cells`
    (`rlrws.prediction.interpolation.vehicle_speed`), into `out`.

    Cell J's speed sits at node s = J + 1 (its downstream edge) and the end values hold
    outside [1, N]. It equals `np.interp` over all rows laid end to end with a gap of two (row
    i's nodes at i (N + 2) + 1 .. N), step for step (the same positions, the same node found,
    NumPy's formula and its NaN rules)."""
    i: cython.Py_ssize_t
    k: cython.Py_ssize_t
    row: cython.Py_ssize_t
    base: cython.Py_ssize_t
    s: cython.double
    x: cython.double
    x_k: cython.double
    lo: cython.double
    hi: cython.double
    slope: cython.double
    y: cython.double
    n: cython.Py_ssize_t = v_cells.shape[1]
    for i in range(rows.shape[0]):
        row = rows[i]
        base = row * (n + 2) + 1  # the row's first node
        s = s_cells[i]
        if s < 1.0:
            s = 1.0
        if s > n:
            s = cython.cast(cython.double, n)
        x = cython.cast(cython.double, row * (n + 2)) + s
        if x != x:  # NaN position: NaN speed, as np.interp
            out[i] = x
            continue
        k = min(max(cython.cast(cython.Py_ssize_t, x) - base, 0), n - 1)  # last node <= x
        while k < n - 1 and cython.cast(cython.double, base + k + 1) <= x:
            k += 1
        while k > 0 and cython.cast(cython.double, base + k) > x:
            k -= 1
        x_k = cython.cast(cython.double, base + k)
        lo = v_cells[row, k]
        if x == x_k or k == n - 1:
            out[i] = lo
            continue
        hi = v_cells[row, k + 1]
        slope = (hi - lo) / (cython.cast(cython.double, base + k + 1) - x_k)
        y = slope * (x - x_k) + lo
        if y != y:  # NumPy tries from the other node, then a flat segment's value
            y = slope * (x - cython.cast(cython.double, base + k + 1)) + hi
            if y != y and lo == hi:
                y = lo
        out[i] = y


@cython.ccall
def advance_capped(
    rho: cython.double[:, :],
    v: cython.double[:, :],
    red: cython.Py_ssize_t,
    constants: tuple,
    out_rho: cython.double[:, :],
    out_v: cython.double[:, :],
) -> None:
    """`rlrws.prediction.ukf.advance` into `out_*`: one PW step (`constants`: `pw_kernel`'s
    nine between the red cell and the outputs), then density capped at jam as `np.minimum`
    does it (a NaN stays NaN)."""
    i: cython.Py_ssize_t
    j: cython.Py_ssize_t
    r: cython.double
    relax_num: cython.double
    keep: cython.double
    kc: cython.double
    rho_c: cython.double
    rho_jam: cython.double
    pressure: cython.double
    eps: cython.double
    v0: cython.double
    r, relax_num, keep, kc, rho_c, rho_jam, pressure, eps, v0 = constants
    pw_kernel(
        rho, v, red, r, relax_num, keep, kc, rho_c, rho_jam, pressure, eps, v0, out_rho, out_v
    )
    for i in range(out_rho.shape[0]):
        for j in range(out_rho.shape[1]):
            if out_rho[i, j] > rho_jam:
                out_rho[i, j] = rho_jam


@cython.ccall
def rollout_kernel(
    rho: cython.double[:, :],
    v: cython.double[:, :],
    red_cells: cython.longlong[:],
    lag: cython.Py_ssize_t,
    veh_rows: cython.Py_ssize_t[:],
    veh_s: cython.double[:],
    veh_v: cython.double[:],
    dt_cells: cython.double,
    constants: tuple,
    traj_rho: cython.double[:, :, :],
    traj_v: cython.double[:, :, :],
    traj_s: cython.double[:, :],
    traj_spd: cython.double[:, :],
) -> None:
    """The look-ahead of `rlrws.prediction.rollout.rollout` into the `traj_*` arrays: `lag`
    catch-up steps, then one step per row of the trajectories, the vehicles driven through
    each step's speeds (s += dt/dx v, v = the interpolated speed)."""
    k: cython.Py_ssize_t
    h: cython.Py_ssize_t
    i: cython.Py_ssize_t
    cur_rho: cython.double[:, :] = np.array(rho, dtype=np.float64)
    cur_v: cython.double[:, :] = np.array(v, dtype=np.float64)
    new_rho: cython.double[:, :] = np.empty_like(cur_rho)
    new_v: cython.double[:, :] = np.empty_like(cur_v)
    s: cython.double[:] = np.array(veh_s, dtype=np.float64)
    spd: cython.double[:] = np.array(veh_v, dtype=np.float64)
    for k in range(lag):
        advance_capped(cur_rho, cur_v, red_cells[k], constants, new_rho, new_v)
        cur_rho, new_rho, cur_v, new_v = new_rho, cur_rho, new_v, cur_v
    traj_rho[0, :, :] = cur_rho
    traj_v[0, :, :] = cur_v
    traj_s[0, :] = s
    traj_spd[0, :] = spd
    for h in range(1, traj_rho.shape[0]):
        advance_capped(cur_rho, cur_v, red_cells[lag + h - 1], constants, new_rho, new_v)
        cur_rho, new_rho, cur_v, new_v = new_rho, cur_rho, new_v, cur_v
        for i in range(s.shape[0]):
            s[i] = s[i] + dt_cells * spd[i]
        speeds_into(cur_v, veh_rows, s, spd)
        traj_rho[h, :, :] = cur_rho
        traj_v[h, :, :] = cur_v
        traj_s[h, :] = s
        traj_spd[h, :] = spd
