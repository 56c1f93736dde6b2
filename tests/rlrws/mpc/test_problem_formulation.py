"""The MPC's symbolic problem is built once a process for one horizon and settings, and each
problem still solves with solvers of its own (a QP solver's hot start is not shared)."""

from __future__ import annotations

from support.empty_road import constant_speed_prediction

from rlrws.bench import STOP_X_M, stopping_state
from rlrws.common.types import Phase, PhaseEvent, SignalTiming
from rlrws.mpc import MpcSettings, MpcWarner
from rlrws.mpc.driver_models import driver_model
from rlrws.mpc.problem import MpcProblem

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
