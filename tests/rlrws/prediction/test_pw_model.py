"""Payne-Whitham model: paper equations, fundamental diagram, conservation, red-light queue."""

from __future__ import annotations

import numpy as np
import pytest

from rlrws.common.params import PAPER_TRAFFIC, TrafficParams
from rlrws.prediction.pw_model import critical_density, equilibrium_speed, pw_step

P = PAPER_TRAFFIC
DT, DX = P.dt_s, P.cell_m


def paper_step(rho: np.ndarray, v: np.ndarray, red: int | None) -> tuple[np.ndarray, np.ndarray]:
    """The paper's equations cell by cell (ghost cells: upstream = cell 0, downstream = last)."""
    n = rho.shape[0]
    rho_new, v_new = np.empty(n), np.empty(n)
    for j in range(n):
        jm, jp = max(j - 1, 0), min(j + 1, n - 1)
        rho_new[j] = rho[j] - DT / DX * (rho[j] * v[j] - rho[jm] * v[jm])
        ve = (
            P.v0_mps
            if rho[j] <= critical_density(P)
            else P.c_mps * (P.rho_jam_veh_per_m / min(rho[j], P.rho_jam_veh_per_m) - 1)
        )
        v_new[j] = (
            v[j]
            - DT / DX * v[j] * (v[j] - v[jm])
            + DT * (ve - v[j]) / P.tau_s
            - DT / DX * P.c0_mps**2 * (rho[jp] - rho[j]) / (rho[j] + P.epsilon_veh_per_m)
        )
        v_new[j] = min(max(v_new[j], 0.0), P.v0_mps)
    if red is not None:
        v_new[red] = 0.0
    return rho_new, v_new


def test_critical_density_is_where_the_branches_meet() -> None:
    rho_c = critical_density(P)
    assert rho_c == pytest.approx(0.130 / (24.6 / 10.14 + 1.0))
    assert rho_c == pytest.approx(0.037945, abs=1e-6)
    assert P.c_mps * (P.rho_jam_veh_per_m / rho_c - 1.0) == pytest.approx(P.v0_mps)


@pytest.mark.parametrize(
    ("rho", "expected_mps"),
    [
        (0.0, 24.6),
        (0.02, 24.6),
        (0.037945, 24.6),
        (0.05, 10.14 * (0.13 / 0.05 - 1)),  # 16.224
        (0.065, 10.14),
        (0.10, 10.14 * 0.3),
        (0.130, 0.0),
        (0.2, 0.0),  # beyond jam: clipped, never negative
        (-0.01, 24.6),  # below zero: clipped
    ],
)
def test_equilibrium_speed_at_known_densities(rho: float, expected_mps: float) -> None:
    assert float(equilibrium_speed(rho, P)) == pytest.approx(expected_mps, abs=2e-3)


def test_equilibrium_speed_is_elementwise_and_monotone() -> None:
    rho = np.linspace(0.0, 0.13, 200).reshape(4, 50)
    ve = equilibrium_speed(rho, P)
    assert ve.shape == rho.shape
    assert np.all(np.diff(ve.ravel()) <= 1e-12)


@pytest.mark.parametrize("red", [None, 0, 7, 24])
def test_pw_step_is_the_paper_equations(red: int | None) -> None:
    rng = np.random.default_rng(3)
    for _ in range(20):
        rho = rng.uniform(0.0, 0.13, 25)
        v = rng.uniform(0.0, 24.6, 25)
        rho_new, v_new = pw_step(rho, v, red, P, DT, DX)
        rho_ref, v_ref = paper_step(rho, v, red)
        np.testing.assert_allclose(rho_new, rho_ref, rtol=0, atol=1e-12)
        np.testing.assert_allclose(v_new, v_ref, rtol=0, atol=1e-9)


def test_pw_step_vectorises_over_leading_axes_and_keeps_inputs() -> None:
    rng = np.random.default_rng(4)
    rho = rng.uniform(0.0, 0.13, (2, 3, 25))
    v = rng.uniform(0.0, 24.6, (2, 3, 25))
    rho0, v0 = rho.copy(), v.copy()
    rho_new, v_new = pw_step(rho, v, 5, P, DT, DX)
    np.testing.assert_array_equal(rho, rho0)
    np.testing.assert_array_equal(v, v0)
    for i in range(2):
        for k in range(3):
            r1, v1 = pw_step(rho[i, k], v[i, k], 5, P, DT, DX)
            np.testing.assert_allclose(rho_new[i, k], r1, atol=1e-15)
            np.testing.assert_allclose(v_new[i, k], v1, atol=1e-12)
    # the same on a Fortran-ordered batch (the layout the estimator uses)
    r_f, v_f = pw_step(np.asfortranarray(rho[0]), np.asfortranarray(v[0]), 5, P, DT, DX)
    np.testing.assert_allclose(r_f, rho_new[0], atol=1e-15)
    np.testing.assert_allclose(v_f, v_new[0], atol=1e-12)


def test_vehicles_are_conserved_on_a_closed_segment() -> None:
    """Empty first cell (no inflow) and a red last cell (no outflow): the count is constant."""
    rng = np.random.default_rng(5)
    rho = rng.uniform(0.005, 0.06, 25)
    v = rng.uniform(5.0, 24.6, 25)
    rho[0] = 0.0
    v[-1] = 0.0
    total0 = rho.sum() * DX
    for _ in range(1500):  # 150 s: everything ends up queued against the last cell
        rho, v = pw_step(rho, v, 24, P, DT, DX)
        assert rho.min() >= 0.0
        assert rho.sum() * DX == pytest.approx(total0, rel=1e-12, abs=1e-12)
    assert v[-1] == 0.0
    assert rho[-1] > P.rho_jam_veh_per_m / 2  # they did move: a jam at the closed end


def test_open_segment_changes_only_by_the_boundary_fluxes() -> None:
    rng = np.random.default_rng(6)
    rho = rng.uniform(0.0, 0.1, 25)
    v = rng.uniform(0.0, 24.6, 25)
    for _ in range(50):
        rho_new, v_new = pw_step(rho, v, None, P, DT, DX)
        inflow, outflow = rho[0] * v[0], rho[-1] * v[-1]
        assert (rho_new.sum() - rho.sum()) * DX == pytest.approx(DT * (inflow - outflow), abs=1e-12)
        rho, v = rho_new, v_new


def test_red_cell_builds_a_queue_and_green_releases_it() -> None:
    n, sc = 25, 20
    rho = np.full(n, 0.025)
    v = np.full(n, P.v0_mps)
    queue_cells = []
    for k in range(1, 601):  # 60 s of red
        rho, v = pw_step(rho, v, sc, P, DT, DX)
        if k in (200, 600):
            queue_cells.append(int(np.sum(v[: sc + 1] < 1.0)))
    assert v[sc] == 0.0
    assert rho[sc] > P.rho_jam_veh_per_m  # PW overfills the stop cell (no hard jam limit)
    assert np.all(v[sc - 3 : sc] < 1.0)  # the cells behind it stand still
    assert np.all(rho[sc - 3 : sc + 1] > critical_density(P))
    assert np.all(rho[sc + 2 :] < 0.005)  # downstream drained
    assert queue_cells[0] >= 2 and queue_cells[1] > queue_cells[0]  # the queue grows backwards
    # green: the stop cell starts to move and vehicles flow over the bar
    downstream0 = rho[sc + 1 :].sum()
    for _ in range(50):
        rho, v = pw_step(rho, v, None, P, DT, DX)
    assert v[sc] > 1.0
    assert rho[sc + 1 :].sum() > downstream0 + 0.05


def test_speeds_stay_in_range_for_wild_input() -> None:
    rng = np.random.default_rng(7)
    rho = rng.uniform(0.0, 0.3, (50, 25))
    v = rng.uniform(0.0, 40.0, (50, 25))
    _, v_new = pw_step(rho, v, None, TrafficParams(), DT, DX)
    assert v_new.min() >= 0.0 and v_new.max() <= P.v0_mps
