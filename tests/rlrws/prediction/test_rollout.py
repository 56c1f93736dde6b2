"""The compiled look-ahead equals the step-by-step NumPy composition it replaces, bit for bit."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rlrws.common.params import PAPER_TRAFFIC
from rlrws.prediction.interpolation import vehicle_speed
from rlrws.prediction.rollout import rollout
from rlrws.prediction.ukf import advance

P = PAPER_TRAFFIC
N = 26


def stepwise(
    rho: np.ndarray,
    v: np.ndarray,
    reds: list[int],
    lag: int,
    rows: np.ndarray,
    s: np.ndarray,
    spd: np.ndarray,
) -> tuple[np.ndarray, ...]:
    """The look-ahead as the predictor wrote it before it was compiled."""
    red = [None if r < 0 else r for r in reds]
    for k in range(lag):
        rho, v = advance(rho, v, red[k], P, P.dt_s)
    out_rho, out_v, out_s, out_spd = [rho], [v], [s], [spd]
    for k in range(lag, len(reds)):
        rho, v = advance(rho, v, red[k], P, P.dt_s)
        s = s + P.dt_s / P.cell_m * spd
        spd = vehicle_speed(v, rows, s)
        out_rho.append(rho)
        out_v.append(v)
        out_s.append(s)
        out_spd.append(spd)
    return tuple(np.array(x) for x in (out_rho, out_v, out_s, out_spd))


@settings(max_examples=40, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    m=st.integers(1, 3),
    lag=st.integers(0, 3),
    horizon=st.integers(0, 40),
    red_from=st.integers(-1, 30),
)
def test_rollout_equals_the_numpy_steps(
    seed: int, m: int, lag: int, horizon: int, red_from: int
) -> None:
    rng = np.random.default_rng(seed)
    rho = rng.uniform(0.0, 0.14, (m, N))  # a little over jam too: the cap must act
    v = rng.uniform(0.0, P.v0_mps, (m, N))
    reds = [N - 2 if 0 <= red_from <= k else -1 for k in range(lag + horizon)]
    rows = rng.integers(0, m, 4).astype(np.intp)
    s = rng.uniform(-1.0, N + 1.0, 4)
    spd = rng.uniform(0.0, P.v0_mps, 4)
    got = rollout(rho, v, np.array(reds), lag, rows, s, spd, P, P.dt_s)
    want = stepwise(rho, v, reds, lag, rows, s, spd)
    for g, w in zip(got, want, strict=True):
        assert g.shape == w.shape
        assert np.array_equal(g, w)


def test_rollout_keeps_its_inputs_and_takes_fortran_slices() -> None:
    batch = np.asfortranarray(np.tile(np.r_[np.full(N, 0.05), np.full(N, 10.0)], (3, 1)))
    rho, v = batch[:, :N], batch[:, N:]
    before = batch.copy()
    rows, s, spd = np.array([0, 1]), np.array([3.0, 7.5]), np.array([10.0, 12.0])
    traj_rho, traj_v, traj_s, traj_spd = rollout(rho, v, np.full(5, -1), 1, rows, s, spd, P, P.dt_s)
    assert np.array_equal(batch, before)
    assert traj_rho.shape == (5, 3, N) and traj_s.shape == (5, 2)
    assert np.array_equal(traj_s[0], s) and np.array_equal(traj_spd[0], spd)


@pytest.mark.parametrize(
    ("reds", "lag", "message"),
    [
        ([N], 0, "red cells"),
        ([-2], 0, "red cells"),
        ([-1], 2, "lag"),
        ([-1], -1, "lag"),
    ],
)
def test_rollout_rejects_what_it_cannot_run(reds: list[int], lag: int, message: str) -> None:
    rho = np.zeros((1, N))
    with pytest.raises(ValueError, match=message):
        rollout(rho, rho, np.array(reds), lag, np.array([0]), np.ones(1), np.ones(1), P, P.dt_s)


def test_rollout_rejects_vehicles_on_rows_it_does_not_have() -> None:
    rho = np.zeros((1, N))
    with pytest.raises(ValueError, match="vehicle rows"):
        rollout(rho, rho, np.array([-1]), 0, np.array([1]), np.ones(1), np.ones(1), P, P.dt_s)


def test_vehicle_speed_rejects_rows_outside_v() -> None:
    with pytest.raises(ValueError, match="rows"):
        vehicle_speed(np.zeros((2, N)), np.array([2]), np.array([3.0]))
    with pytest.raises(ValueError, match="one shape"):
        vehicle_speed(np.zeros((2, N)), np.array([0, 1]), np.array([3.0]))
