"""The MPC's symbolic problem is built once a process for one horizon and settings, and each
problem still solves with solvers of its own (a QP solver's hot start is not shared)."""

from __future__ import annotations

import casadi as ca
import numpy as np
from support.empty_road import constant_speed_prediction

from rlrws.bench import STOP_X_M, stopping_state
from rlrws.common.types import Phase, PhaseEvent, SignalTiming
from rlrws.mpc import MpcSettings, MpcWarner
from rlrws.mpc.driver_models import driver_model
from rlrws.mpc.problem import MpcProblem, ProblemData

RED_LIGHT = SignalTiming(0.0, (PhaseEvent(Phase.RED, likely_end_s=1000.0),))


def test_problems_of_one_horizon_and_settings_share_their_formulation() -> None:
    settings, driver = MpcSettings(), driver_model("linear")
    first, second = MpcProblem(30, driver, settings), MpcProblem(30, driver, settings)
    assert first._nlp is second._nlp
    assert first._rollout is second._rollout
    assert not first._lbx.flags.writeable  # shared: nobody may change it
    assert MpcProblem(40, driver, settings)._nlp is not first._nlp


def _values(warner: MpcWarner) -> list[tuple[float, tuple[float, ...]]]:
    out = []
    for t in range(6):
        ego = stopping_state(-250.0, 24.6, STOP_X_M, float(t))
        result = warner.solve(float(t), ego, constant_speed_prediction(t, ego), RED_LIGHT)
        out.append((result.value, tuple(result.plan_u)))
    return out


def test_a_new_warner_solves_as_the_first_did_after_it_solved() -> None:
    first = _values(MpcWarner())
    assert _values(MpcWarner()) == first


def test_a_floored_first_move_never_comes_back_a_tolerance_below_its_floor() -> None:
    """A realtime run showed u = 9.99999999999998, green, where the floor of 10 (yellow) was
    set because the ego had to stop: the solver met the bound within its tolerance only."""
    settings = MpcSettings()
    problem = MpcProblem(10, driver_model(settings.driver_model), settings)
    data = ProblemData(
        x0_m=-100.0, v0_mps=15.0, a_prev_mps2=0.0, v_ref_mps=np.full(10, 15.0),
        red_ub_m=np.full(10, np.inf), gap_min_ub_m=np.full(10, np.inf),
        gap_max_lb_m=np.full(10, -np.inf), terminal_stop=False, terminal_x_lb_m=-np.inf,
    )  # fmt: skip
    solver = problem.solver("qpoases")

    class AHairBelow:
        """The real solver, its first move returned 2e-14 below the bound it was given."""

        def __call__(self, **kwargs: object) -> dict[str, ca.DM]:
            res = solver(**kwargs)
            x = np.asarray(res["x"]).ravel()
            x[0] = float(np.asarray(kwargs["lbx"]).ravel()[0]) - 2e-14
            return {**res, "x": ca.DM(x)}

        def stats(self) -> dict[str, object]:
            return solver.stats()

    problem._solvers["qpoases"] = AHairBelow()  # type: ignore[assignment]
    floored = problem.solve("qpoases", data, np.zeros(problem.n_decision), first_move_min=10.0)
    assert floored.u[0] == 10.0 and floored.decision[0] == 10.0
    free = problem.solve("qpoases", data, np.zeros(problem.n_decision))
    assert free.u[0] < problem._lbx[0] + 1e-12  # unfloored: what the solver gave, as it is
