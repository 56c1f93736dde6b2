"""UKF over the cell densities and speeds of the window, built on filterpy.

State x = [rho_0 .. rho_{N-1}, v_0 .. v_{N-1}] (veh/m, m/s), dimension n = 2N: 52 with the
paper's 500 m of 20 m cells ahead of the ego plus the cell behind it (see `predictor`).

Sigma points. filterpy's `MerweScaledSigmaPoints` with alpha = 1, beta = 0 and kappa >= 0
(default 0). Its weights are W0 = kappa / (n + kappa) and Wi = 1 / (2 (n + kappa)): at n = 52
and kappa = 0 the centre weight is 0 and the 104 others are 1/104 (0.01 at n = 50): a plain
equally weighted sample, Wc = Wm. Why not the alternatives:

- Merwe with the textbook alpha = 1e-3 puts lambda = alpha^2 (n + kappa) - n ~ -n, so
  W0 = lambda / (n + lambda) ~ -1e6 with Wi ~ +1e4: the mean and covariance become
  differences of huge numbers, and any nonlinearity (here the clipping to the physical range
  and the kinks of the fundamental diagram) is amplified a millionfold into P.
- Julier's kappa = 3 - n (-47 at n = 50) gives W0 = (3 - n)/3 = -15.7: still a negative
  centre weight, and P can lose positive definiteness whenever the centre point moves
  differently from the others. The settings therefore reject kappa < 0.
- With every weight >= 0 the predicted covariance is a weighted sum of outer products plus Q,
  hence positive definite by construction, and the predicted mean is a convex combination of
  propagated sigma points. Since the transition maps every point into the physical box
  (0 <= rho <= rho_jam, 0 <= v <= v0), the predicted mean is physical too, without touching P.
  The price is the spread: points sit at sqrt(n + kappa) ~ 7 standard deviations, which the
  box clipping handles; that is the cost of sane weights in 50 dimensions. One consequence:
  a mean on a bound (free-flow speed v0) loses the half of its spread beyond the bound at each
  step, so the filter is more confident at free flow than a Gaussian would be; the process
  noise keeps that variance from collapsing.
- The symmetric 2n+1 set is preferred to Julier's simplex set (n+1 points): the extra 50
  points cost little since one NumPy call advances all points, and the symmetric set has no
  spurious third moment.

Speed. filterpy calls fx and hx once per sigma point in Python and forms the covariance with
an (2n+1)^2 diagonal matrix; at n = 50 that alone exceeds the 1 ms update budget. `BatchUKF`
keeps filterpy's filter (state, weights, predict/update sequence) and overrides only
`compute_process_sigmas`, `cross_variance` and `update` so that fx and hx take all sigma
points at once; the unscented transform is passed in the same way (filterpy's `UT=` hook).

Physical range and P. The transition clips sigma points into the box before and after the
PW step, so every propagated point is physical. After an update the mean is projected onto
the box (clipped) and P is left as it is: projecting P would make it singular at the bounds.
P is symmetrised after every step, and its square root falls back from Cholesky to an
eigenvalue-floored factor if rounding ever makes it indefinite, so P stays symmetric positive
definite over long runs.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from filterpy.kalman import MerweScaledSigmaPoints, UnscentedKalmanFilter
from scipy.linalg import get_lapack_funcs

from rlrws.common.params import TrafficParams
from rlrws.prediction.interpolation import measurement_matrix
from rlrws.prediction.pw_model import pw_step

_EIG_FLOOR_REL = 1e-12


_POTRF = get_lapack_funcs("potrf", dtype=np.float64)
"""LAPACK's Cholesky factorisation, the routine `scipy.linalg.cholesky` calls for a float64
matrix: called directly, without that function's checks, which cost a third as much again as
factoring the 52 x 52 P (twice per UKF step)."""


def robust_sqrt(p: np.ndarray) -> np.ndarray:
    """Upper factor U with U^T U = P (P float64); eigenvalue-floored if P is not
    numerically PD."""
    factor, info = _POTRF(p, lower=False, overwrite_a=False, clean=True)
    if info == 0:
        return factor
    if info < 0:
        raise ValueError(f"LAPACK potrf: illegal value in argument {-info}")
    w, vecs = np.linalg.eigh(0.5 * (p + p.T))
    floor = _EIG_FLOOR_REL * max(float(np.max(np.abs(w))), 1e-30)
    return np.sqrt(np.maximum(w, floor))[:, None] * vecs.T


def advance(
    rho: np.ndarray, v: np.ndarray, red_cell: int | None, params: TrafficParams, dt_s: float
) -> tuple[np.ndarray, np.ndarray]:
    """The estimator's transition on physical states: one PW step, density capped at jam.

    The paper's PW model has no hard jam limit (a long red queue overfills, see `pw_model`),
    so the estimator caps density at rho_jam; speeds are already in [0, v0].
    """
    rho_new, v_new = pw_step(rho, v, red_cell, params, dt_s, params.cell_m)
    np.minimum(rho_new, params.rho_jam_veh_per_m, out=rho_new)
    return rho_new, v_new


class BatchSigmaPoints(MerweScaledSigmaPoints):
    """filterpy's Merwe set and weights, with the points built in one vectorised step."""

    def sigma_points(self, x: np.ndarray, P: np.ndarray) -> np.ndarray:  # noqa: N803
        lambda_ = self.alpha**2 * (self.n + self.kappa) - self.n
        u = self.sqrt((lambda_ + self.n) * P)
        return np.vstack((x, x + u, x - u))


def unscented_transform(
    sigmas: np.ndarray,
    wm: np.ndarray,
    wc: np.ndarray,
    noise_cov: np.ndarray | None = None,
    mean_fn: Callable | None = None,
    residual_fn: Callable | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Weighted mean and covariance of sigma points (filterpy's UT without the diag matmul).

    Same signature as filterpy's `unscented_transform` so it plugs into its `UT=` hook; the
    state is a plain vector, so mean_fn and residual_fn are not needed and not used.
    """
    x = wm @ sigmas
    y = sigmas - x
    p = (y.T * wc) @ y
    if noise_cov is not None:
        p += noise_cov
    return x, p


class BatchUKF(UnscentedKalmanFilter):
    """filterpy UKF whose fx and hx map all sigma points (rows) in one call."""

    def compute_process_sigmas(self, dt: float, fx: Callable | None = None, **fx_args) -> None:
        fx = self.fx if fx is None else fx
        self.sigmas_f = fx(self.points_fn.sigma_points(self.x, self.P), dt, **fx_args)

    def cross_variance(
        self, x: np.ndarray, z: np.ndarray, sigmas_f: np.ndarray, sigmas_h: np.ndarray
    ) -> np.ndarray:
        return ((sigmas_f - x).T * self.Wc) @ (sigmas_h - z)

    def update(
        self,
        z: np.ndarray,
        R: np.ndarray | None = None,  # noqa: N803
        UT: Callable | None = None,  # noqa: N803
        hx: Callable | None = None,
        **hx_args,
    ) -> None:
        """filterpy's update with hx applied to all sigma points at once; len(z) may vary."""
        hx = self.hx if hx is None else hx
        ut = unscented_transform if UT is None else UT
        r = self.R if R is None else R
        self.sigmas_h = hx(self.sigmas_f, **hx_args)
        zp, self.S = ut(self.sigmas_h, self.Wm, self.Wc, r)
        pxz = self.cross_variance(self.x, zp, self.sigmas_f, self.sigmas_h)
        self.SI = np.linalg.inv(self.S)
        self.K = pxz @ self.SI
        self.y = z - zp
        self.x = self.x + self.K @ self.y
        self.P = self.P - self.K @ self.S @ self.K.T
        self.z = np.array(z, copy=True)
        self.x_post = self.x.copy()
        self.P_post = self.P.copy()


class TrafficUKF:
    """The estimator of one window: filterpy UKF + PW transition + physical box + sliding.

    Pure apart from its own state: every method takes the inputs it needs (red cell,
    measurements) and never reads a clock.
    """

    def __init__(
        self,
        params: TrafficParams,
        n_cells: int,
        sigma_kappa: float,
        process_var: np.ndarray,
        prior_x: np.ndarray,
        prior_var: np.ndarray,
    ) -> None:
        self.params = params
        self.n_cells = n_cells
        n = 2 * n_cells
        points = BatchSigmaPoints(
            n, alpha=1.0, beta=0.0, kappa=sigma_kappa, sqrt_method=robust_sqrt
        )
        self.prior_x = prior_x
        self.prior_var = prior_var
        self.lower = np.zeros(n)
        self.upper = np.concatenate(
            (np.full(n_cells, params.rho_jam_veh_per_m), np.full(n_cells, params.v0_mps))
        )
        self.kf = BatchUKF(
            dim_x=n,
            dim_z=1,
            dt=params.dt_s,
            hx=_linear_hx,
            fx=self.transition,
            points=points,
            sqrt_fn=robust_sqrt,
        )
        self.kf.Q = np.diag(process_var)
        self.innovation: tuple[np.ndarray, np.ndarray] | None = None
        """The last update's innovation y and its covariance S (copies); None since a reset."""
        self.reset()

    def reset(self) -> None:
        """Back to the free-flow prior (start, long gap, or a non-finite estimate)."""
        self.kf.x = self.prior_x.copy()
        self.kf.P = np.diag(self.prior_var)
        self.innovation = None

    @property
    def x(self) -> np.ndarray:
        return self.kf.x

    @property
    def P(self) -> np.ndarray:  # noqa: N802
        return self.kf.P

    def box(self, x: np.ndarray) -> np.ndarray:
        """Clip states (rows) into 0 <= rho <= rho_jam, 0 <= v <= v0."""
        return np.minimum(np.maximum(x, self.lower), self.upper)

    def transition(self, sigmas: np.ndarray, dt: float, red_cell: int | None) -> np.ndarray:
        """f(x) for all sigma points: clip each row into the box, then `advance`."""
        n = self.n_cells
        boxed = np.asfortranarray(self.box(sigmas))  # cells along memory: faster PW slicing
        rho, v = advance(boxed[:, :n], boxed[:, n:], red_cell, self.params, dt)
        return np.concatenate((rho, v), axis=1)

    def predict(self, red_cell: int | None) -> None:
        """One model step of dt (the paper's 0.1 s) with the signal state of that step."""
        self.kf.predict(UT=unscented_transform, red_cell=red_cell)
        self._tidy()

    def update(self, s_cells: np.ndarray, speeds_mps: np.ndarray, std_mps: np.ndarray) -> None:
        """Update with vehicle speeds at positions s_cells (cells from the window start)."""
        if s_cells.size == 0:
            return
        h = measurement_matrix(s_cells, self.n_cells)
        # sigma points of the current (x, P): a shift or reset may have happened since predict
        self.kf.sigmas_f = self.kf.points_fn.sigma_points(self.kf.x, self.kf.P)
        self.kf.update(speeds_mps, R=np.diag(std_mps**2), UT=unscented_transform, h=h)
        self.innovation = (self.kf.y.copy(), self.kf.S.copy())
        self.kf.x = self.box(self.kf.x)
        self._tidy()

    def shift(self, d_cells: int) -> None:
        """Slide the window d cells downstream (negative: upstream); new cells get the prior."""
        n = self.n_cells
        if abs(d_cells) >= n:
            self.reset()
            return
        j = np.arange(n) + d_cells
        keep_cell = (j >= 0) & (j < n)
        src = np.concatenate((j, j + n))
        keep = np.concatenate((keep_cell, keep_cell))
        x_new = self.prior_x.copy()
        x_new[keep] = self.kf.x[src[keep]]
        p_new = np.diag(self.prior_var)
        p_new[np.ix_(keep, keep)] = self.kf.P[np.ix_(src[keep], src[keep])]
        self.kf.x = x_new
        self.kf.P = p_new

    def _tidy(self) -> None:
        p = self.kf.P
        self.kf.P = 0.5 * (p + p.T)
        if not (np.all(np.isfinite(self.kf.x)) and np.all(np.isfinite(self.kf.P))):
            self.reset()


def _linear_hx(sigmas: np.ndarray, h: np.ndarray) -> np.ndarray:
    """hx for all sigma points: the interpolated speeds are linear in the state."""
    return sigmas @ h.T
