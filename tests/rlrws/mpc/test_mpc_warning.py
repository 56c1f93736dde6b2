"""The MPC warning along scripted approaches, its two solver paths and its fallbacks.

The ego's path is scripted (a uniform stop, or its speed kept) and the prediction is that of
an empty road, so each test poses the MPC the same problems; the warning in closed loop with
SUMO and the driver is tested in MIL and the rig (tests/hil)."""

import dataclasses

import numpy as np
import pytest
from support.empty_road import constant_speed_prediction

from rlrws.bench import STOP_X_M, stopping_state
from rlrws.common.display import RED, YELLOW, warning_color
from rlrws.common.types import Phase, PhaseEvent, SignalTiming, TrafficPrediction, VehicleState
from rlrws.mpc import MpcResult, MpcSettings, MpcWarner
from rlrws.mpc.problem import SLACK_RED, MpcProblem

RED_LIGHT = SignalTiming(0.0, (PhaseEvent(Phase.RED, likely_end_s=1000.0),))
FOLLOWER_DECEL_MPS2 = 24.6**2 / (2 * (STOP_X_M + 250.0))
"""The uniform stop from 24.6 m/s at 250 m, 2.5 m before the bar: 1.22 m/s^2."""


def _approach(
    warner: MpcWarner, stop_x_m: float | None, duration_s: float = 40.0
) -> list[tuple[VehicleState, MpcResult]]:
    """One solve a second along the ego's scripted path from -250 m at 24.6 m/s (stop_x_m
    None: it keeps its speed, as a driver ignoring the warning does), until the bar."""
    out = []
    for t in range(round(duration_s)):
        ego = stopping_state(-250.0, 24.6, stop_x_m, float(t))
        if ego.x_m >= 0.0:
            break
        out.append((ego, warner.solve(float(t), ego, constant_speed_prediction(t, ego), RED_LIGHT)))
    return out


@pytest.fixture(scope="module")
def follower() -> list[tuple[VehicleState, MpcResult]]:
    return _approach(MpcWarner(), STOP_X_M)


def test_along_a_gentle_stop_the_warning_advises_about_that_braking(follower) -> None:
    moving = [(ego, r) for ego, r in follower if ego.v_mps > 1.0]
    assert len(moving) > 15 and all(r.ok for _, r in moving)
    advised = np.array([r.advised_accel_mps2 for _, r in moving])
    assert np.all(advised < 0.0)
    assert np.median(advised) == pytest.approx(-FOLLOWER_DECEL_MPS2, abs=0.02)
    # the last seconds ask a little more: the scripted stop does not bend to the plan
    assert np.all(advised >= -1.4)


def test_follower_warning_stays_moderate(follower) -> None:
    values = [r.value for _, r in follower]
    assert max(values) < 30.0
    assert {warning_color(v) for v in values} <= {"green", YELLOW}


def test_ignoring_driver_gets_a_growing_warning_that_turns_red() -> None:
    before = [r.value for ego, r in _approach(MpcWarner(), None, 8.0)]
    assert np.all(np.diff(before) > 0.0)
    assert warning_color(before[0]) == YELLOW
    assert warning_color(before[-1]) == RED


def _situations() -> list[tuple[float, VehicleState]]:
    """States a follower and an ignoring driver go through before the bar."""
    return [
        (ego.stamp_s, ego)
        for stop_x_m in (STOP_X_M, None)
        for t in range(12)
        if (ego := stopping_state(-250.0, 24.6, stop_x_m, float(t))).x_m < 0.0
    ]


def test_qp_and_ipopt_paths_agree_on_the_linear_model() -> None:
    qp, ipopt = MpcWarner(), MpcWarner(MpcSettings(solver="ipopt"))
    assert qp.path == "qpoases" and ipopt.path == "ipopt"
    worst = 0.0
    for now_s, ego in _situations():
        prediction = constant_speed_prediction(now_s, ego)
        a = qp.solve(now_s, ego, prediction, RED_LIGHT)
        b = ipopt.solve(now_s, ego, prediction, RED_LIGHT)
        assert a.ok and b.ok
        worst = max(worst, float(np.max(np.abs(np.array(a.plan_u) - np.array(b.plan_u)))))
    assert worst <= 1e-3


def test_nonlinear_driver_model_solves_with_ipopt_and_brakes_gently() -> None:
    warner = MpcWarner(MpcSettings(driver_model="proximity"))
    assert warner.path == "ipopt"
    moving = [(ego, r) for ego, r in _approach(warner, STOP_X_M) if ego.v_mps > 1.0]
    assert moving and all(r.ok for _, r in moving)
    advised = [r.advised_accel_mps2 for _, r in moving]
    assert max(advised) < 0.0 and min(advised) > -2.0


def test_qp_solver_with_a_nonlinear_model_is_refused() -> None:
    with pytest.raises(ValueError, match="linear"):
        MpcWarner(MpcSettings(solver="qp", driver_model="proximity"))


def test_failed_solve_falls_back_to_the_braking_needed_to_stop() -> None:
    warner = MpcWarner(MpcSettings(solver="ipopt", ipopt_max_iter=1))  # cannot converge
    ego = VehicleState(0.0, -60.0, 20.0)
    result = warner.solve(0.0, ego, constant_speed_prediction(0.0, ego), RED_LIGHT)
    assert not result.ok
    assert result.solver == "fallback"
    assert "Maximum_Iterations_Exceeded" in result.reason
    expected_accel = -(20.0**2) / (2 * (60.0 - 2.5))
    assert result.advised_accel_mps2 == pytest.approx(expected_accel)


def test_speeding_ego_still_gets_a_braking_plan() -> None:
    ego = VehicleState(0.0, -150.0, 35.0)  # above v_max = 29.5 m/s
    result = MpcWarner().solve(0.0, ego, constant_speed_prediction(0.0, ego), RED_LIGHT)
    assert result.ok
    assert result.value > 60.0  # 35 m/s in 147.5 m needs about 4.2 m/s^2: red


def test_solver_exception_becomes_a_flagged_fallback(monkeypatch: pytest.MonkeyPatch) -> None:
    warner = MpcWarner()
    ego = VehicleState(0.0, -150.0, 20.0)
    prediction = constant_speed_prediction(0.0, ego)
    first = warner.solve(0.0, ego, prediction, RED_LIGHT)
    assert first.ok

    def broken(*args: object, **kwargs: object) -> None:
        raise RuntimeError("solver crashed")

    monkeypatch.setattr(warner.problem(first.case.n_steps), "solve", broken)
    result = warner.solve(1.0, VehicleState(1.0, -130.0, 19.0), prediction, RED_LIGHT)
    assert not result.ok
    assert "solver crashed" in result.reason
    expected_accel = -(19.0**2) / (2 * (130.0 - 2.5))
    assert result.advised_accel_mps2 == pytest.approx(expected_accel)


@pytest.mark.parametrize("failure", ["raises", "unsuccessful"])
def test_a_fallback_without_a_stop_is_no_advice_not_the_previous_green(
    monkeypatch: pytest.MonkeyPatch, failure: str
) -> None:
    """Under a long green the case logic has the ego pass; a failed solve has no plan to
    trust for that pass: no advice (uncoloured), never the previous plan's green."""
    green = SignalTiming(0.0, (PhaseEvent(Phase.GREEN, likely_end_s=100.0),))
    warner = MpcWarner()
    ego = VehicleState(0.0, -150.0, 15.0)
    first = warner.solve(0.0, ego, constant_speed_prediction(0.0, ego), green)
    assert first.ok and not first.case.ego_stops
    assert warning_color(first.plan_u[5]) == "green"  # what the fallback used to show
    problem = warner.problem(first.case.n_steps)
    solve = problem.solve

    def failing(*args: object, **kwargs: object) -> object:
        if failure == "raises":
            raise RuntimeError("boom")
        return dataclasses.replace(solve(*args, **kwargs), success=False, status="Infeasible")

    monkeypatch.setattr(problem, "solve", failing)
    result = warner.solve(1.0, ego, constant_speed_prediction(1.0, ego), green)
    assert not result.ok
    assert (result.value, result.advised_accel_mps2) == (0.0, 0.0)
    assert not result.advice
    assert "not coloured" in result.reason


def test_plan_holds_each_warning_for_one_warning_period() -> None:
    ego = VehicleState(0.0, -200.0, 22.0)
    result = MpcWarner().solve(0.0, ego, constant_speed_prediction(0.0, ego), RED_LIGHT)
    blocks = np.array(result.plan_u).reshape(-1, 5)
    assert np.all(blocks == blocks[:, :1])
    assert len(set(blocks[:, 0].round(6))) > 1  # the moves themselves differ


def test_red_slack_shows_when_the_ego_can_no_longer_stop() -> None:
    warner = MpcWarner()
    early, late = VehicleState(0.0, -200.0, 20.0), VehicleState(0.0, -30.0, 24.0)
    calm = warner.solve(0.0, early, constant_speed_prediction(0.0, early), RED_LIGHT)
    warner.reset()
    hopeless = warner.solve(0.0, late, constant_speed_prediction(0.0, late), RED_LIGHT)
    assert calm.slacks[SLACK_RED] == pytest.approx(0.0, abs=1e-6)
    assert hopeless.slacks[SLACK_RED] > 1.0
    assert hopeless.value == pytest.approx(90.0)  # full braking at the 4.5 m/s^2 bound


def _with_lead(now_s: float, ego: VehicleState, lead_x_m: float, lead_v_mps: float):
    pred = constant_speed_prediction(now_s, ego)
    t = pred.dt_s * np.arange(pred.ego_x_m.shape[0])
    return dataclasses.replace(
        pred,
        lead_x_m=lead_x_m + lead_v_mps * t,
        lead_v_mps=np.full(t.shape, lead_v_mps),
        lead_x_std_m=np.zeros(t.shape),
    )


def test_lead_seen_braking_between_warnings_moves_the_stop_point_back() -> None:
    warner = MpcWarner()
    first = warner.solve(0.0, VehicleState(0.0, -120.0, 14.0), _with_lead(
        0.0, VehicleState(0.0, -120.0, 14.0), -80.0, 10.0), RED_LIGHT)  # fmt: skip
    ego = VehicleState(1.0, -106.0, 14.0)
    braked = warner.solve(1.0, ego, _with_lead(1.0, ego, -71.0, 8.0), RED_LIGHT)
    # seen braking at 2 m/s^2 from 8 m/s: stops 16 m on, at -55 m
    assert braked.case.stop_x_m == pytest.approx(-55.0 - 2.5 - 0.5 * 2.0 * 1.5**2)
    assert braked.case.stop_x_m < first.case.stop_x_m
    other = MpcWarner()
    other.solve(0.0, VehicleState(0.0, -120.0, 14.0), _with_lead(
        0.0, VehicleState(0.0, -120.0, 14.0), -80.0, 10.0), RED_LIGHT)  # fmt: skip
    jumped = other.solve(1.0, ego, _with_lead(1.0, ego, -40.0, 8.0), RED_LIGHT)
    assert jumped.case.stop_x_m > braked.case.stop_x_m  # another vehicle: no braking seen


# platoon-green-to-red at t = 29 s: yellow until 4.9 s from now, red for a minute after. The
# lead (90 m ahead at 16.2 m/s) is 0.9 m short of the bar at the red onset, so it has to stop;
# the ego (170 m out at 15 m/s, braking at 0.6 m/s^2) cannot reach the bar before the red.
YELLOW_ENDING = SignalTiming(
    0.0,
    (
        PhaseEvent(Phase.YELLOW, min_end_s=4.9, likely_end_s=4.9),
        PhaseEvent(Phase.RED, likely_end_s=64.9),
    ),
)
BEHIND_PLATOON = VehicleState(0.0, -169.9, 15.0, -0.6)


def test_ego_behind_a_lead_that_must_stop_is_not_told_to_accelerate() -> None:
    warner = MpcWarner()
    pred = _with_lead(0.0, BEHIND_PLATOON, -80.3, 16.2)
    result = warner.solve(0.0, BEHIND_PLATOON, pred, YELLOW_ENDING)
    assert result.ok and result.case.ego_stops and not result.case.lead_clears
    # the lead's trajectory rolls on through the bar; the maximum spacing must not make the
    # ego keep up with it: the plan brakes all the way, as the stop 165 m on needs
    assert min(result.plan_u) >= 0.0
    assert result.value >= 10.0  # it stays a warning (yellow), as it was before
    assert float(result.plan_v_mps[-1]) < BEHIND_PLATOON.v_mps


@pytest.mark.parametrize("cap", [True, False])
def test_the_lead_speed_cap_is_a_setting(monkeypatch: pytest.MonkeyPatch, cap: bool) -> None:
    import rlrws.mpc.warning as module

    seen: list[float] = []
    real = module.plan_case

    def spy(*args: object, **kwargs: object):  # type: ignore[no-untyped-def]
        seen.append(kwargs["lead_speed_cap_mps"])  # type: ignore[arg-type]
        return real(*args, **kwargs)

    monkeypatch.setattr(module, "plan_case", spy)
    warner = MpcWarner(MpcSettings(lead_speed_cap=cap))
    warner.solve(0.0, BEHIND_PLATOON, _with_lead(0.0, BEHIND_PLATOON, -80.3, 16.2), YELLOW_ENDING)
    assert (seen[0] == pytest.approx(16.2)) if cap else seen[0] == float("inf")


# road-red-queue (rlrws-hil run road-red-queue, the warner's ego in recording.mcap's
# /rlrws-warner/warner/warning plans): red until t = 55 s, five cars waiting at the bar that
# the warner cannot see (lead_info "none"). The warning was yellow (13.4) for 25 s; at 38.5 s
# the driver brakes at up to 3 m/s^2 to keep his gap to the queue, and at 39 and 40 s the MPC
# eased off to 9.8 and 5.9: green while the light is red ahead and a stop is needed.
RED_UNTIL_55 = SignalTiming(
    0.0, (PhaseEvent(Phase.RED, likely_end_s=55.0), PhaseEvent(Phase.GREEN))
)
BEHIND_UNSEEN_QUEUE = (
    VehicleState(38.0, -59.34, 8.69, -0.67),  # following the warning
    VehicleState(39.0, -51.11, 7.02, -2.88),  # braking for the queue
    VehicleState(40.0, -45.21, 4.41, -2.37),
    VehicleState(41.0, -41.90, 2.39, -1.70),
    VehicleState(42.0, -39.90, 1.08, -1.00),
    VehicleState(43.0, -39.20, 0.42, -0.50),  # at rest behind the queue
)


def _queue_values(warner: MpcWarner, upto: int = len(BEHIND_UNSEEN_QUEUE)) -> list[MpcResult]:
    """The warner's decisions along the first `upto` states behind the queue."""
    return [
        warner.solve(ego.stamp_s, ego, constant_speed_prediction(ego.stamp_s, ego), RED_UNTIL_55)
        for ego in BEHIND_UNSEEN_QUEUE[:upto]
    ]


def test_a_stop_warning_is_not_withdrawn_to_green_when_the_driver_brakes_harder() -> None:
    results = _queue_values(MpcWarner())
    assert all(r.ok and r.case.ego_stops for r in results)
    assert results[0].value == pytest.approx(13.39, abs=0.01)  # one solve, as before
    moving = [r for ego, r in zip(BEHIND_UNSEEN_QUEUE, results, strict=True) if ego.v_mps > 0.5]
    assert len(moving) == 5
    # floored at the yellow band's start (braking at 0.5 m/s^2): never green, never "speed up"
    assert [warning_color(r.value) for r in moving] == [YELLOW] * 5
    assert all(r.value == pytest.approx(10.0) for r in moving[1:])
    assert all(r.advised_accel_mps2 < 0.0 for r in moving)
    # the shown value and the published plan agree: the plan's first second is that value
    assert all(r.plan_u[0] == pytest.approx(r.value) for r in moving)
    # at rest (0.42 m/s, below the 0.5 m/s that braking at u = 10 takes away in a second)
    # the plan's own value is shown
    assert results[-1].value < 10.0


def test_without_the_floor_the_mpc_eases_off_to_green() -> None:
    """The cause, with the floor switched off: an ego slower than its stop profile is asked
    to hold its speed and brake later (v_ref never rises above its speed), and from 7 m/s,
    48 m before its stop, less than 0.5 m/s^2 (u = 10) is needed."""
    results = _queue_values(MpcWarner(MpcSettings(stop_warning_floor=False)))
    assert results[0].value == pytest.approx(13.39, abs=0.01)
    assert results[1].value == pytest.approx(9.83, abs=0.01)
    assert results[2].value == pytest.approx(5.94, abs=0.01)
    assert warning_color(results[1].value) == warning_color(results[2].value) == "green"


def test_a_slow_ego_far_from_a_red_is_warned_too() -> None:
    """No warning before is needed: 10 m/s 100 m before a red needs 0.51 m/s^2 of braking,
    and the plan alone (hold the speed, brake later) would show green."""
    ego = VehicleState(0.0, -100.0, 10.0)
    red = SignalTiming(0.0, (PhaseEvent(Phase.RED, likely_end_s=25.0), PhaseEvent(Phase.GREEN)))
    off = MpcWarner(MpcSettings(stop_warning_floor=False))
    plain = off.solve(0.0, ego, constant_speed_prediction(0.0, ego), red)
    assert plain.case.ego_stops and warning_color(plain.value) == "green"
    result = MpcWarner().solve(0.0, ego, constant_speed_prediction(0.0, ego), red)
    assert result.ok and result.value == pytest.approx(10.0)


def test_the_floor_ends_when_no_stop_is_needed() -> None:
    """A red that ends before the ego can get to the bar asks for no stop: no floor."""
    ego = BEHIND_UNSEEN_QUEUE[2]
    ends = SignalTiming(0.0, (PhaseEvent(Phase.RED, likely_end_s=41.0), PhaseEvent(Phase.GREEN)))
    result = MpcWarner().solve(40.0, ego, constant_speed_prediction(40.0, ego), ends)
    assert result.ok and not result.case.ego_stops
    assert result.value < 10.0


def test_a_failed_solve_is_floored_too(monkeypatch: pytest.MonkeyPatch) -> None:
    warner = MpcWarner()
    (first,) = _queue_values(warner, 1)
    monkeypatch.setattr(
        warner.problem(first.case.n_steps),
        "solve",
        lambda *a, **k: (_ for _ in ()).throw(RuntimeError("boom")),
    )
    ego = BEHIND_UNSEEN_QUEUE[2]  # 4.41 m/s, 42.7 m to the stop point: 0.23 m/s^2 would do
    result = warner.solve(40.0, ego, constant_speed_prediction(40.0, ego), RED_UNTIL_55)
    assert not result.ok and result.case.ego_stops
    assert result.value == pytest.approx(10.0)


def test_the_ipopt_path_is_floored_alike() -> None:
    qp = _queue_values(MpcWarner(), 3)
    ipopt = _queue_values(MpcWarner(MpcSettings(solver="ipopt")), 3)
    assert all(r.ok for r in ipopt)
    assert [r.value for r in ipopt] == pytest.approx([r.value for r in qp], abs=1e-3)
    assert ipopt[2].value == pytest.approx(10.0, abs=1e-6)


# A nominal field stream: the green ends in 4 s and a red follows; the ego is 87 m out at
# 13 m/s. The Payne-Whitham prediction relaxes the ego to the free-flow speed within a
# second (as the real prediction does on an empty road), so it has the ego past the bar by
# the red onset, and the case logic planned a pass: green, +1 m/s^2 (u = -20, the most the
# plan may advise), the plan reaching the bar 5.6 s out, 1.6 s into the red.
FIELD_GREEN_ENDING = SignalTiming(
    0.0,
    (
        PhaseEvent(Phase.GREEN, min_end_s=4.0, max_end_s=4.0),
        PhaseEvent(Phase.RED, min_end_s=30.0, max_end_s=30.0),
        PhaseEvent(Phase.GREEN),
    ),
)
FIELD_EGO = VehicleState(0.0, -87.0, 13.0)


def _relaxing_to_free_flow(now_s: float, ego: VehicleState) -> TrafficPrediction:
    """The empty road's prediction with the ego's speed relaxing to 24.6 m/s within 1 s."""
    empty = constant_speed_prediction(now_s, ego)
    t = empty.dt_s * np.arange(empty.ego_x_m.shape[0])
    v = np.minimum(ego.v_mps + (24.6 - ego.v_mps) * t, 24.6)
    x = ego.x_m + np.concatenate([[0.0], np.cumsum(0.5 * (v[1:] + v[:-1]) * empty.dt_s)])
    return dataclasses.replace(empty, ego_x_m=x, ego_v_mps=v)


def _plan_crossing_s(result: MpcResult) -> float:
    return result.plan_t_s[int(np.argmax(np.asarray(result.plan_x_m) >= 0.0))]


def test_a_pass_the_plan_cannot_make_before_the_red_is_planned_as_a_stop() -> None:
    prediction = _relaxing_to_free_flow(0.0, FIELD_EGO)
    assert np.interp(4.0, prediction.times_s(), prediction.ego_x_m) > 0.0  # "clears"
    result = MpcWarner().solve(0.0, FIELD_EGO, prediction, FIELD_GREEN_ENDING)
    assert result.ok and result.case.ego_stops
    assert warning_color(result.value) == YELLOW and result.advised_accel_mps2 < 0.0
    assert max(result.plan_x_m) < 0.0  # the plan stops before the bar
    assert "pass re-planned as a stop" in result.reason
    assert result.slacks[SLACK_RED] == pytest.approx(0.0, abs=1e-6)  # 0.97 m/s^2 stops it


def test_without_the_re_plan_the_mpc_plans_the_pass_into_the_red() -> None:
    """The cause, with the re-plan switched off (`replan_late_pass`): the case logic trusts
    the prediction, and nothing in the problem keeps the pass from the red (the red-light
    constraint holds only for an ego before the bar at the onset)."""
    warner = MpcWarner(MpcSettings(replan_late_pass=False))
    prediction = _relaxing_to_free_flow(0.0, FIELD_EGO)
    result = warner.solve(0.0, FIELD_EGO, prediction, FIELD_GREEN_ENDING)
    assert result.ok and not result.case.ego_stops
    assert result.value == pytest.approx(-20.0) and result.advised_accel_mps2 == pytest.approx(1.0)
    assert _plan_crossing_s(result) == pytest.approx(5.6, abs=0.2)  # 1.6 s into the red


def test_a_pass_that_clears_before_the_red_is_not_re_planned() -> None:
    """The same ego under a green that lasts until 8 s: the plan makes it, one solve."""
    green = SignalTiming(
        0.0, (PhaseEvent(Phase.GREEN, min_end_s=8.0, max_end_s=8.0), PhaseEvent(Phase.RED))
    )
    result = MpcWarner().solve(0.0, FIELD_EGO, _relaxing_to_free_flow(0.0, FIELD_EGO), green)
    assert result.ok and not result.case.ego_stops and result.reason == ""
    assert _plan_crossing_s(result) < 8.0


@pytest.mark.parametrize("failure", ["raises", "unsuccessful"])
def test_a_failed_solve_near_the_bar_on_red_is_never_green(
    monkeypatch: pytest.MonkeyPatch, failure: str
) -> None:
    """An ego creeping up to the bar on red (the field case: the QP failed three times near
    the bar and each fallback was green, braking to stop 2.5 m before the bar asking for
    almost nothing at that speed): every fallback is at least a warning."""
    warner = MpcWarner()

    def failing(self: MpcProblem, *args: object, **kwargs: object) -> object:
        if failure == "raises":
            raise RuntimeError("infeasible")
        return dataclasses.replace(real(self, *args, **kwargs), success=False, status="Infeasible")

    real = MpcProblem.solve
    monkeypatch.setattr(MpcProblem, "solve", failing)
    creeping = [VehicleState(t, -4.0 + 0.3 * t, 0.3) for t in (0.0, 1.0, 2.0)]
    results = [
        warner.solve(ego.stamp_s, ego, constant_speed_prediction(ego.stamp_s, ego), RED_LIGHT)
        for ego in creeping
    ]
    assert [warning_color(r.value) for r in results] == [YELLOW] * 3
    assert all(not r.ok and r.case.ego_stops and r.advice for r in results)
    assert all(r.advised_accel_mps2 < 0.0 for r in results)
    assert all("fallback: the stop value, at least a warning" in r.reason for r in results)
