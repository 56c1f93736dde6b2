"""The MPC problem of Section 3.2 in CasADi, built once per horizon length, solved many times.

Single shooting on the warning values: the decision vector is one warning value per warning
period (1 s: the display holds a value that long, so the plan does too; 10 values for the
10 s horizon) plus five slacks (gamma_v and gamma_x of the terminal stop, one on the
red-light constraint, one on each spacing constraint); positions and speeds are the Euler
(dt 0.2 s) roll-out through the driver model. Letting u change every 0.2 s would plan moves
the driver never sees: the first 0.2 s of such a plan, held for 1 s, overshoots when the
plan rides a constraint (following a lead that stops) and the warning then oscillates.

Everything that changes between solves is numeric input: the initial state, the previous
acceleration (for the first jerk) and v_ref are parameters; which constraints hold
is set by their bounds (an inactive constraint gets an infinite bound), so the structure, the
sparsity and the solver never change and a warm start stays meaningful.

The same symbolic problem feeds IPOPT (nlpsol, any driver model) and, when the driver model
is linear, a conic QP solver (qpsol): with a linear model the roll-out is linear in u, the
objective quadratic and every constraint linear.

The red-light and spacing constraints carry slacks with large quadratic penalties, like the
paper's terminal slacks: an ego already too fast or too close to satisfy them still gets the
hardest braking plan instead of an infeasible problem.
"""

from __future__ import annotations

import functools
import time
from dataclasses import dataclass

import casadi as ca
import numpy as np

from rlrws.mpc.banner import banner_once
from rlrws.mpc.driver_models import DriverModel
from rlrws.mpc.settings import MpcSettings

N_SLACKS = 5
SLACK_TERMINAL_SPEED, SLACK_TERMINAL_POSITION, SLACK_RED, SLACK_GAP_MIN, SLACK_GAP_MAX = range(5)
N_FIXED_PARAMS = 3  # x0, v0, a_prev

QP_OPTIONS: dict[str, dict[str, object]] = {
    "qrqp": {"print_iter": False, "print_header": False, "print_info": False},
    "osqp": {
        "osqp": {
            "verbose": False,
            "eps_abs": 1e-9,
            "eps_rel": 1e-9,
            "max_iter": 50000,
        },
    },
    "qpoases": {"printLevel": "none"},
    "proxqp": {"proxqp": {"verbose": False, "eps_abs": 1e-9}},
    "piqp": {"piqp": {"verbose": False, "eps_abs": 1e-9, "eps_rel": 1e-10}},
}


@dataclass(frozen=True, slots=True)
class ProblemData:
    """The numbers of one solve. Arrays have one entry per step k = 1..N.

    Bounds use +-inf for an inactive constraint: red_ub_m bounds x + tau v (red steps),
    gap_min_ub_m bounds x + h_min v (minimum spacing), gap_max_lb_m bounds x from below
    (maximum spacing), terminal_x_lb_m bounds x_N from below (terminal stop, with v_N = 0
    when terminal_stop).
    """

    x0_m: float
    v0_mps: float
    a_prev_mps2: float
    v_ref_mps: np.ndarray
    red_ub_m: np.ndarray
    gap_min_ub_m: np.ndarray
    gap_max_lb_m: np.ndarray
    terminal_stop: bool
    terminal_x_lb_m: float


@dataclass(frozen=True, slots=True)
class RawSolution:
    """Solver output. u has N entries (one per step, each move repeated over its period),
    x_m/v_mps N + 1 (k = 0 is the initial state); decision is the solver's vector."""

    u: np.ndarray
    x_m: np.ndarray
    v_mps: np.ndarray
    a_mps2: np.ndarray
    slacks: np.ndarray
    decision: np.ndarray
    success: bool
    status: str
    solve_ms: float


@dataclass(frozen=True, slots=True)
class _Formulation:
    """The symbolic problem of one horizon length (`formulation`): what a solver is built
    from, and the roll-out of a decision to positions, speeds and accelerations. Nothing of
    it changes when solved (the bounds are read-only; each `MpcProblem` builds its own
    solvers, whose memory, a QP solver's hot start, is the problem's own)."""

    nlp: dict[str, ca.SX]
    rollout: ca.Function
    lbx: np.ndarray
    ubx: np.ndarray


FORMULATIONS = 16
"""How many symbolic problems a process keeps (`formulation`): the horizon stages of a few
warner settings."""


@functools.lru_cache(maxsize=FORMULATIONS)
def formulation(
    n_steps: int, hold_steps: int, driver: DriverModel, settings: MpcSettings
) -> _Formulation:
    """The symbolic problem of `n_steps` steps, built once a process for the same driver
    model and settings: building it is most of a warner's start-up in a forked process
    (about 60 ms of CPU for the three stages), and a fork server's warm-up core
    (`hil.run.zygote.warm`) builds those of the default settings before any run forks."""
    n_moves = -(-n_steps // hold_steps)
    prm, w = settings.params, settings.weights
    n, dt = n_steps, prm.dt_s

    u = ca.SX.sym("u", n_moves)
    slack = ca.SX.sym("slack", N_SLACKS)
    p = ca.SX.sym("p", N_FIXED_PARAMS + n)
    x_k, v_k, a_prev = p[0], p[1], p[2]
    v_ref = p[N_FIXED_PARAMS:]
    xs, vs, accels = [x_k], [v_k], []
    cost = 0
    for k in range(n):
        a_k = driver.accel(u[k // hold_steps], x_k, v_k)
        x_k, v_k = x_k + dt * v_k, v_k + dt * a_k
        jerk = (a_k - a_prev) / dt
        cost += dt * (w.accel * a_k**2 + w.jerk * jerk**2 + w.speed * (v_k - v_ref[k]) ** 2)
        xs.append(x_k)
        vs.append(v_k)
        accels.append(a_k)
        a_prev = a_k
    x_all, v_all, a_all = ca.vertcat(*xs), ca.vertcat(*vs), ca.vertcat(*accels)
    x_fut, v_fut = x_all[1:], v_all[1:]
    cost += (
        w.terminal_speed * slack[SLACK_TERMINAL_SPEED] ** 2
        + w.terminal_position * slack[SLACK_TERMINAL_POSITION] ** 2
        + w.red_slack * slack[SLACK_RED] ** 2
        + w.spacing_slack * (slack[SLACK_GAP_MIN] ** 2 + slack[SLACK_GAP_MAX] ** 2)
    )
    g = ca.vertcat(
        a_all,
        v_fut,
        x_fut + prm.tau_tl_s * v_fut - slack[SLACK_RED],
        x_fut + prm.h_min_s * v_fut - slack[SLACK_GAP_MIN],
        x_fut + slack[SLACK_GAP_MAX],
        v_all[n] - slack[SLACK_TERMINAL_SPEED],
        x_all[n] + slack[SLACK_TERMINAL_POSITION],
    )
    lbx = np.concatenate([np.full(n_moves, prm.u_min), np.zeros(N_SLACKS)])
    ubx = np.concatenate([np.full(n_moves, prm.u_max), np.full(N_SLACKS, np.inf)])
    lbx.setflags(write=False)
    ubx.setflags(write=False)
    return _Formulation(
        nlp={"x": ca.vertcat(u, slack), "p": p, "f": cost, "g": g},
        rollout=ca.Function("rollout", [u, p], [x_all, v_all, a_all]),
        lbx=lbx,
        ubx=ubx,
    )


class MpcProblem:
    """One horizon length (N steps) of the warning MPC with its lazily built solvers."""

    def __init__(self, n_steps: int, driver: DriverModel, settings: MpcSettings) -> None:
        self.n_steps = n_steps
        self.hold_steps = max(1, round(settings.params.update_period_s / settings.params.dt_s))
        self.n_moves = -(-n_steps // self.hold_steps)
        self.driver = driver
        self.settings = settings
        symbolic = formulation(n_steps, self.hold_steps, driver, settings)
        self._nlp = symbolic.nlp
        self._rollout = symbolic.rollout
        self._lbx = symbolic.lbx
        self._ubx = symbolic.ubx
        self._solvers: dict[str, ca.Function] = {}
        self._solved: set[str] = set()  # the paths whose solver has solved once

    @property
    def n_decision(self) -> int:
        return self.n_moves + N_SLACKS

    def solver(self, path: str) -> ca.Function:
        """'ipopt' or a QP backend name; built on first use and cached."""
        if path not in self._solvers:
            self._solvers[path] = self._build(path)
        return self._solvers[path]

    def _build(self, path: str) -> ca.Function:
        name = f"rlrws_mpc_{path}_{self.n_steps}"
        if path == "ipopt":
            opts = {
                "print_time": False,
                "error_on_fail": False,
                "ipopt": {
                    "print_level": 0,
                    "sb": "yes",
                    "tol": self.settings.ipopt_tol,
                    "max_iter": self.settings.ipopt_max_iter,
                    "bound_relax_factor": 0.0,
                    "mu_target": 1e-12,
                },
            }
            return ca.nlpsol(name, "ipopt", self._nlp, opts)
        if not self.driver.is_linear:
            raise ValueError(
                f"the QP path needs a linear driver model; {self.driver.name!r} is not"
            )
        if path not in QP_OPTIONS:
            raise ValueError(f"unknown QP backend {path!r}; known: {', '.join(QP_OPTIONS)}")
        opts = {"print_time": False, "error_on_fail": False, **QP_OPTIONS[path]}
        with banner_once():
            return ca.qpsol(name, path, self._nlp, opts)

    def bounds(self, data: ProblemData) -> tuple[np.ndarray, np.ndarray]:
        """lbg, ubg for one solve (the constraint order of __init__). The speed bound is
        raised to the initial speed of an ego already above v_max, so a speeding ego still
        gets a (braking) plan instead of an infeasible problem."""
        prm, n = self.settings.params, self.n_steps
        inf = np.full(n, np.inf)
        term_v = (0.0, 0.0) if data.terminal_stop else (-np.inf, np.inf)
        lbg = np.concatenate(
            [
                np.full(n, -prm.b_mps2),
                np.zeros(n),
                -inf,
                -inf,
                data.gap_max_lb_m,
                [term_v[0], data.terminal_x_lb_m],
            ]
        )
        ubg = np.concatenate(
            [
                np.full(n, prm.a_max_mps2),
                np.full(n, max(prm.v_max_mps, data.v0_mps)),
                data.red_ub_m,
                data.gap_min_ub_m,
                inf,
                [term_v[1], np.inf],
            ]
        )
        return lbg, ubg

    def parameters(self, data: ProblemData) -> np.ndarray:
        return np.concatenate([[data.x0_m, data.v0_mps, data.a_prev_mps2], data.v_ref_mps])

    def solve(
        self,
        path: str,
        data: ProblemData,
        warm_start: np.ndarray,
        first_move_min: float | None = None,
    ) -> RawSolution:
        """Solve with `path`; solver failures come back as success=False, not exceptions.
        `first_move_min` raises the lower bound of the first move (the warning shown now)
        to it (never above u_max): see `rlrws.mpc.warning.MpcWarner.solve`."""
        solver = self.solver(path)
        lbg, ubg = self.bounds(data)
        p = self.parameters(data)
        lbx = self._lbx
        if first_move_min is not None:
            lbx = lbx.copy()
            lbx[0] = min(max(lbx[0], first_move_min), self._ubx[0])
        t0 = time.perf_counter()
        if path in self._solved:
            res = solver(x0=warm_start, p=p, lbx=lbx, ubx=self._ubx, lbg=lbg, ubg=ubg)
        else:  # a solver's first solve is when qpOASES prints its notice again
            with banner_once():
                res = solver(x0=warm_start, p=p, lbx=lbx, ubx=self._ubx, lbg=lbg, ubg=ubg)
            self._solved.add(path)
        solve_ms = 1e3 * (time.perf_counter() - t0)
        stats = solver.stats()
        z = np.asarray(res["x"]).ravel()
        if first_move_min is not None:
            # the floor is the warning shown now: a first move a solver's tolerance below it
            # (10 - 2e-14 at a floor of 10) would be shown green while the ego has to stop
            z[0] = max(z[0], lbx[0])
        moves = z[: self.n_moves]
        x_m, v_mps, a_mps2 = (np.asarray(arr).ravel() for arr in self._rollout(moves, p))
        success = bool(stats.get("success", False)) and bool(np.all(np.isfinite(z)))
        return RawSolution(
            u=np.repeat(moves, self.hold_steps)[: self.n_steps],
            x_m=x_m,
            v_mps=v_mps,
            a_mps2=a_mps2,
            slacks=z[self.n_moves :],
            decision=z,
            success=success,
            status=str(stats.get("return_status", stats.get("unified_return_status", ""))),
            solve_ms=solve_ms,
        )
