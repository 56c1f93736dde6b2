"""The compiled kernels (`rlrws.prediction._kernels`) give the floats of their source run as
Python (`rlrws.prediction.kernels`) to the last bit, NaNs, signed zeros and array layouts
included; the loader takes the compiled module only where it is current."""

from __future__ import annotations

import logging
from types import ModuleType

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rlrws.common.params import PAPER_TRAFFIC
from rlrws.prediction import compiled
from rlrws.prediction import kernels as python_kernels
from rlrws.prediction.pw_model import kernel_constants

P = PAPER_TRAFFIC
N = 26
CONSTANTS = kernel_constants(P, P.dt_s, P.cell_m)
BUILT = compiled.kernels() is not python_kernels

needs_compiled = pytest.mark.skipif(
    not BUILT, reason="the warner's kernels are not compiled here (make compiled)"
)


def _compiled() -> ModuleType:
    import rlrws.prediction._kernels as module

    return module


def same(a: np.ndarray, b: np.ndarray) -> bool:
    """Equal to the bit: the same values, NaNs in the same places, the same signs of zero."""
    return bool(
        np.array_equal(a, b, equal_nan=True) and np.array_equal(np.signbit(a), np.signbit(b))
    )


def _cells(rng: np.random.Generator, m: int, nan_share: float, fortran: bool) -> np.ndarray:
    """Densities and speeds a little outside the physical range, some of them NaN."""
    rho = rng.uniform(-0.01, 0.16, (m, N))
    v = rng.uniform(-1.0, 30.0, (m, N))
    for a in (rho, v):
        a[rng.random((m, N)) < nan_share] = np.nan
    both = np.stack((rho, v))
    return np.asfortranarray(both) if fortran else both


@needs_compiled
@settings(max_examples=60, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    m=st.integers(1, 105),
    red=st.integers(-1, N - 1),
    nan_share=st.sampled_from([0.0, 0.05]),
    fortran=st.booleans(),
)
def test_a_pw_step_is_the_pythons_to_the_bit(
    seed: int, m: int, red: int, nan_share: float, fortran: bool
) -> None:
    rho, v = _cells(np.random.default_rng(seed), m, nan_share, fortran)
    results = []
    for module in (python_kernels, _compiled()):
        out_rho, out_v = np.empty((m, N)), np.empty((m, N))
        module.pw_kernel(rho, v, red, *CONSTANTS, out_rho, out_v)
        results.append((out_rho, out_v))
    (py_rho, py_v), (c_rho, c_v) = results
    assert same(c_rho, py_rho) and same(c_v, py_v)


@needs_compiled
@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), m=st.integers(1, 3), k=st.integers(0, 12))
def test_interpolated_speeds_are_the_pythons_to_the_bit(seed: int, m: int, k: int) -> None:
    rng = np.random.default_rng(seed)
    _, v = _cells(rng, m, 0.05, fortran=True)
    rows = rng.integers(0, m, k).astype(np.intp)
    s = rng.uniform(-3.0, N + 3.0, k)
    s[rng.random(k) < 0.1] = np.nan
    s[rng.random(k) < 0.2] = rng.integers(0, N + 1)  # on a node
    outs = []
    for module in (python_kernels, _compiled()):
        out = np.empty(k)
        module.speeds_into(v, rows, s, out)
        outs.append(out)
    assert same(outs[1], outs[0])


@needs_compiled
@settings(max_examples=30, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    m=st.integers(1, 3),
    lag=st.integers(0, 3),
    horizon=st.integers(0, 30),
)
def test_a_look_ahead_is_the_pythons_to_the_bit(seed: int, m: int, lag: int, horizon: int) -> None:
    rng = np.random.default_rng(seed)
    rho, v = (np.ascontiguousarray(a) for a in _cells(rng, m, 0.02, fortran=False))
    reds = np.where(rng.random(lag + horizon) < 0.5, N - 2, -1).astype(np.int64)
    rows = rng.integers(0, m, 4).astype(np.intp)
    s, spd = rng.uniform(-1.0, N + 1.0, 4), rng.uniform(0.0, 20.0, 4)
    trajectories = []
    for module in (python_kernels, _compiled()):
        out = [np.empty((horizon + 1, m, N)), np.empty((horizon + 1, m, N))]
        out += [np.empty((horizon + 1, 4)), np.empty((horizon + 1, 4))]
        module.rollout_kernel(rho, v, reds, lag, rows, s, spd, 0.1, CONSTANTS, *out)
        trajectories.append(out)
    assert all(same(c, p) for c, p in zip(trajectories[1], trajectories[0], strict=True))


@needs_compiled
def test_a_division_by_zero_is_ieees_in_both() -> None:
    rho = np.full((1, 3), -1.0)  # rho + eps = 0 where eps is 1
    v = np.ones((1, 3))
    constants = (*CONSTANTS[:7], 1.0, CONSTANTS[8])
    outs = []
    for module in (python_kernels, _compiled()):
        out_rho, out_v = np.empty((1, 3)), np.empty((1, 3))
        with np.errstate(divide="ignore", invalid="ignore"):
            module.pw_kernel(rho, v, -1, *constants, out_rho, out_v)
        outs.append(out_v)
    assert np.isnan(outs[0][0, 0]) and same(outs[1], outs[0])


@needs_compiled
def test_the_loader_takes_the_compiled_module_only_while_it_is_current(
    monkeypatch: pytest.MonkeyPatch, caplog: pytest.LogCaptureFixture
) -> None:
    assert compiled.kernels() is _compiled()
    assert compiled.source_digest() == _compiled().SOURCE_DIGEST
    compiled.kernels.cache_clear()
    try:
        monkeypatch.setenv(compiled.KERNELS_ENV, "python")
        assert compiled.kernels() is python_kernels
        compiled.kernels.cache_clear()
        monkeypatch.delenv(compiled.KERNELS_ENV)
        monkeypatch.setattr(compiled, "source_digest", lambda: "another source")
        with caplog.at_level(logging.WARNING, logger=compiled.__name__):
            assert compiled.kernels() is python_kernels
        assert "out of date (make compiled)" in caplog.text
    finally:
        compiled.kernels.cache_clear()
        monkeypatch.undo()
        assert compiled.kernels() is _compiled()
