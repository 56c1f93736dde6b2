"""Driver models, horizon schedule, reference speed and case logic of the MPC."""

import math

import casadi as ca
import numpy as np
import pytest

from rlrws.common.types import Phase, PhaseEvent, SignalTiming, TrafficPrediction
from rlrws.mpc.cases import (
    LEAD_ACCEL_MPS2,
    capped_trajectory,
    earliest_arrival_s,
    plan_case,
    planning_phase,
    red_interval,
    spacing_relief_m,
)
from rlrws.mpc.driver_models import DRIVER_MODELS, driver_model, warning_for_accel
from rlrws.mpc.reference import reference_trajectory
from rlrws.mpc.schedule import horizon_stage, horizon_steps
from rlrws.mpc.settings import MpcSettings

SETTINGS = MpcSettings()


@pytest.mark.parametrize("name", sorted(DRIVER_MODELS))
def test_driver_model_is_the_same_function_in_numpy_and_casadi(name: str) -> None:
    model = driver_model(name)
    u, x, v = ca.SX.sym("u"), ca.SX.sym("x"), ca.SX.sym("v")
    symbolic = ca.Function("f", [u, x, v], [model.accel(u, x, v)])
    for args in [(50.0, -250.0, 24.6), (-20.0, -10.0, 3.0), (90.0, 0.0, 0.0)]:
        assert float(symbolic(*args)) == pytest.approx(float(model.accel(*args)))
    assert ca.is_linear(model.accel(u, x, v), ca.vertcat(u, x, v)) == model.is_linear


def test_paper_driver_model_is_minus_u_over_20() -> None:
    assert driver_model("linear").accel(40.0, -100.0, 10.0) == pytest.approx(-2.0)


def test_nonlinear_driver_brakes_less_far_from_the_bar() -> None:
    model = driver_model("proximity")
    assert model.accel(50.0, -300.0, 20.0) > model.accel(50.0, -10.0, 20.0)


def test_warning_for_accel_inverts_the_model_and_clips() -> None:
    for name in DRIVER_MODELS:
        model = driver_model(name)
        u = warning_for_accel(model, -1.5, -120.0, 15.0, -20.0, 100.0)
        assert model.accel(u, -120.0, 15.0) == pytest.approx(-1.5, abs=1e-9)
        assert warning_for_accel(model, -50.0, -120.0, 15.0, -20.0, 100.0) == 100.0


def test_unknown_driver_model_names_the_known_ones() -> None:
    with pytest.raises(ValueError, match="linear"):
        driver_model("aggressive")
    with pytest.raises(ValueError, match="unknown driver model"):
        MpcSettings(driver_model="aggressive")


@pytest.mark.parametrize(
    ("distance_m", "horizon_s", "d_tl_m", "steps"),
    [
        (250.0, 10.0, 20.0, 50),
        (60.0, 10.0, 15.0, 50),
        (45.0, 10.0, 15.0, 50),
        (40.0, 8.0, 10.0, 40),
        (25.0, 8.0, 10.0, 40),
        (20.0, 6.0, 5.0, 30),
        (3.0, 6.0, 5.0, 30),
    ],
)
def test_horizon_schedule(distance_m: float, horizon_s: float, d_tl_m: float, steps: int) -> None:
    stage = horizon_stage(distance_m)
    assert (stage.horizon_s, stage.d_tl_m) == (horizon_s, d_tl_m)
    assert horizon_steps(stage.horizon_s, 0.2) == steps


def test_reference_is_free_flow_on_green() -> None:
    x_ref, v_ref = reference_trajectory(-200.0, 20.0, 50, 0.2, 24.6, None)
    assert np.all(v_ref == 24.6)
    assert x_ref[0] == pytest.approx(-200.0 + 0.2 * 24.6)


def test_red_reference_falls_to_zero_before_the_bar() -> None:
    x_ref, v_ref = reference_trajectory(-60.0, 12.0, 50, 0.2, 24.6, (-2.5, 1.0, 1.0))
    assert np.all(np.diff(v_ref) <= 1e-12)
    assert v_ref[-1] < 0.1
    assert np.all(x_ref <= -2.5)


def test_late_ego_reference_starts_at_its_state_with_uniform_braking() -> None:
    # 24.6 m/s with 247.5 m of room needs 1.2226 m/s^2, more than the 1.0 comfortable value
    _, v_ref = reference_trajectory(-250.0, 24.6, 50, 0.2, 24.6, (-2.5, 1.0, 1.0))
    decel = -np.diff(np.concatenate([[24.6], v_ref])) / 0.2
    assert decel[:20] == pytest.approx(np.full(20, 24.6**2 / (2 * 247.5)), rel=0.02)


def test_red_reference_never_asks_a_slow_or_standing_ego_to_speed_up() -> None:
    _, v_ref = reference_trajectory(-39.0, 0.0, 50, 0.2, 24.6, (-2.5, 1.0, 1.0))
    assert np.all(v_ref == 0.0)  # standing behind a queue the warner cannot see: stay
    _, v_ref = reference_trajectory(-150.0, 8.0, 50, 0.2, 24.6, (-2.5, 1.0, 1.0))
    assert np.all(v_ref <= 8.0) and np.all(np.diff(v_ref) <= 1e-12)


def test_early_ego_cruises_then_brakes_comfortably() -> None:
    _, v_ref = reference_trajectory(-480.0, 24.6, 50, 0.2, 24.6, (-2.5, 1.0, 1.0))
    assert v_ref[0] == pytest.approx(24.6, abs=1e-3)  # 480 m is far enough to cruise first


def test_planning_phase_continues_the_cycle_past_the_known_end() -> None:
    timing = SignalTiming(0.0, (PhaseEvent(Phase.GREEN, likely_end_s=5.0),))
    assert planning_phase(timing, 2.0) is Phase.GREEN
    assert planning_phase(timing, 6.0) is Phase.RED
    red = SignalTiming(0.0, (PhaseEvent(Phase.RED, min_end_s=4.0, max_end_s=5.0),))
    assert planning_phase(red, 6.0) is Phase.GREEN
    unknown_end = SignalTiming(0.0, (PhaseEvent(Phase.RED),))
    assert planning_phase(unknown_end, 1e6) is Phase.RED
    # J2735: minEndTime is only the earliest end; without a maxEndTime the red may last
    earliest_only = SignalTiming(0.0, (PhaseEvent(Phase.RED, min_end_s=5.0),))
    assert planning_phase(earliest_only, 1e6) is Phase.RED


def _prediction(ego_x0: float, ego_v: float, lead: tuple[float, float] | None) -> TrafficPrediction:
    t = 0.1 * np.arange(101)
    lead_x = lead_v = lead_std = None
    if lead is not None:
        lead_x = lead[0] + lead[1] * t
        lead_v = np.full(101, lead[1])
        lead_std = np.full(101, 0.5)
    return TrafficPrediction(
        0.0,
        0.1,
        ego_x0 + ego_v * t,
        np.full(101, ego_v),
        lead_x,
        lead_v,
        lead_std,
        np.array([0.0, 20.0]),
        np.zeros(1),
        np.zeros(1),
    )


def _case(x0: float, v0: float, timing: SignalTiming, lead: tuple[float, float] | None = None):
    stage = horizon_stage(-x0)
    n = horizon_steps(stage.horizon_s, 0.2)
    return plan_case(0.0, x0, v0, 0.0, _prediction(x0, v0, lead), timing, stage, n, SETTINGS)


GREEN_LONG = SignalTiming(
    0.0,
    (
        PhaseEvent(Phase.GREEN, likely_end_s=20.0),
        PhaseEvent(Phase.YELLOW, likely_end_s=24.0),
        PhaseEvent(Phase.RED, likely_end_s=60.0),
    ),
)
RED_LONG = SignalTiming(0.0, (PhaseEvent(Phase.RED, likely_end_s=60.0),))
YELLOW_SOON = SignalTiming(
    0.0,
    (
        PhaseEvent(Phase.GREEN, likely_end_s=1.0),
        PhaseEvent(Phase.YELLOW, likely_end_s=4.0),
        PhaseEvent(Phase.RED, likely_end_s=60.0),
    ),
)


def test_ego_that_clears_on_green_gets_no_red_constraints() -> None:
    case = _case(-150.0, 20.0, GREEN_LONG)
    assert not case.ego_stops
    assert np.all(np.isinf(case.data.red_ub_m))
    assert not case.terminal
    assert np.all(case.data.v_ref_mps == SETTINGS.v_free_mps)


def test_ego_arriving_on_red_gets_the_red_constraint_on_red_steps() -> None:
    case = _case(-250.0, 24.6, RED_LONG)
    assert case.ego_stops
    assert np.all(case.data.red_ub_m == 0.0)
    assert not case.terminal  # the reference still rolls at t_f
    assert not case.lead_present


def test_terminal_stop_once_the_reference_stops_within_d_tl() -> None:
    case = _case(-50.0, 10.0, RED_LONG)
    assert case.terminal
    assert case.data.terminal_stop
    assert case.data.terminal_x_lb_m == -15.0


def test_both_stop_uses_both_spacing_constraints_and_no_terminal() -> None:
    case = _case(-50.0, 10.0, RED_LONG, lead=(-25.0, 8.0))
    assert case.lead_present and not case.lead_clears
    assert np.all(np.isfinite(case.data.gap_min_ub_m))
    assert np.all(np.isfinite(case.data.gap_max_lb_m))
    assert not case.terminal


def test_lead_clears_but_ego_does_not_keeps_min_spacing_and_terminal() -> None:
    # lead crosses in the yellow (t < 4 s), the ego only after the red onset
    case = _case(-50.0, 10.0, YELLOW_SOON, lead=(-20.0, 15.0))
    assert case.lead_clears and case.ego_stops
    assert np.all(np.isfinite(case.data.gap_min_ub_m))
    assert np.all(np.isinf(case.data.gap_max_lb_m))
    assert case.terminal
    # the spacing bound is the lead's position minus beta*sigma, d_min and the time gap term
    lead_x_1 = -20.0 + 15.0 * 0.2
    assert case.data.gap_min_ub_m[0] == pytest.approx(lead_x_1 - 0.5 - SETTINGS.params.d_min_m)


def test_ego_behind_a_stopping_lead_aims_behind_the_lead() -> None:
    case = _case(-50.0, 10.0, RED_LONG, lead=(-10.0, 0.0))  # lead standing 10 m before the bar
    assert case.stop_x_m < -10.0 - SETTINGS.params.d_min_m
    assert case.x_ref_m[-1] <= case.stop_x_m + 1e-9


@pytest.mark.parametrize(
    "timing",
    [
        GREEN_LONG,
        RED_LONG,
        YELLOW_SOON,
        SignalTiming(0.0, (PhaseEvent(Phase.GREEN),)),
        SignalTiming(0.0, (PhaseEvent(Phase.RED, likely_end_s=3.0),)),
        SignalTiming(0.0, ()),
    ],
)
def test_red_interval_matches_planning_phase(timing: SignalTiming) -> None:
    for now_s in (-1.0, 0.0, 2.0, 10.0, 30.0, 70.0):
        red = red_interval(timing, now_s)
        t = np.linspace(now_s, now_s + 100.0, 1001)
        stop = np.array([planning_phase(timing, ti) not in (Phase.GREEN, Phase.YELLOW) for ti in t])
        if red is None:
            assert not stop.any()
            continue
        onset_s, end_s = red
        inside = (t >= onset_s) & (t < end_s)
        first_stop = int(np.argmax(stop)) if stop.any() else len(t)
        assert np.all(stop[inside])  # the interval is red throughout
        assert not stop[:first_stop].any() and t[first_stop] == pytest.approx(onset_s, abs=0.11)
        if math.isfinite(end_s) and end_s < t[-1]:
            assert planning_phase(timing, end_s + 1e-6) in (Phase.GREEN, Phase.YELLOW)


def test_earliest_arrival_accelerates_to_the_free_speed() -> None:
    assert earliest_arrival_s(-246.0, 24.6, 2.6, 24.6) == pytest.approx(10.0)
    # from standstill 2.6 m before the bar: 0.5 * 2.6 t^2 = 2.6 -> t = sqrt(2)
    assert earliest_arrival_s(-2.6, 0.0, 2.6, 24.6) == pytest.approx(math.sqrt(2.0))
    assert earliest_arrival_s(1.0, 5.0, 2.6, 24.6) == 0.0


def _creeping_prediction(x0: float, v0: float, creep_v: float) -> TrafficPrediction:
    """What the PW model predicts for a vehicle nearing the red cell: it slows to a creep."""
    t = 0.1 * np.arange(101)
    v = np.maximum(v0 - 2.0 * t, creep_v)
    x = x0 + np.concatenate([[0.0], np.cumsum(0.1 * v[:-1])])
    return TrafficPrediction(
        0.0, 0.1, x, v, None, None, None, np.array([0.0, 20.0]), np.zeros(1), np.zeros(1)
    )


def test_ego_predicted_to_creep_up_to_the_bar_past_the_red_end_still_stops() -> None:
    # single-red at 50 m: the PW prediction slows the ego in the red cell and extrapolating its
    # creep says it crosses after the red ends; it can get there long before, so it must stop
    timing = SignalTiming(0.0, (PhaseEvent(Phase.RED, likely_end_s=20.0),))
    stage = horizon_stage(50.0)
    n = horizon_steps(stage.horizon_s, 0.2)
    pred = _creeping_prediction(-50.0, 9.8, 1.1)
    case = plan_case(0.0, -50.0, 9.8, 0.0, pred, timing, stage, n, SETTINGS)
    assert case.ego_stops
    assert np.all(case.data.red_ub_m == 0.0)


def test_stopped_ego_before_a_red_keeps_the_red_constraint() -> None:
    case = _case(-2.8, 0.0, RED_LONG)
    assert case.ego_stops
    assert np.all(case.data.red_ub_m == 0.0)


def test_red_ending_before_the_ego_can_arrive_asks_for_no_stop() -> None:
    timing = SignalTiming(
        0.0, (PhaseEvent(Phase.RED, likely_end_s=5.0), PhaseEvent(Phase.GREEN, likely_end_s=50.0))
    )
    case = _case(-400.0, 24.6, timing)
    assert not case.ego_stops and not case.terminal
    assert np.all(case.data.v_ref_mps == SETTINGS.v_free_mps)
    red_steps = np.isfinite(case.data.red_ub_m)  # held over the red, inactive so far out
    assert red_steps[:24].all() and not red_steps[25:].any()


def test_lead_waiting_at_the_red_does_not_clear() -> None:
    case = _case(-60.0, 10.0, RED_LONG, lead=(-8.0, 0.0))
    assert case.lead_present and not case.lead_clears


def test_phases_are_planned_on_the_safe_side_of_min_max_likely() -> None:
    timing = SignalTiming(
        0.0,
        (
            PhaseEvent(Phase.GREEN, min_end_s=3.0, likely_end_s=8.0, max_end_s=12.0),
            PhaseEvent(Phase.RED, min_end_s=20.0, likely_end_s=25.0, max_end_s=30.0),
        ),
    )
    assert planning_phase(timing, 2.9) is Phase.GREEN
    assert planning_phase(timing, 3.1) is Phase.RED  # a green may end at its min end
    assert planning_phase(timing, 29.0) is Phase.RED  # a red may last to its max end
    assert planning_phase(timing, 31.0) is Phase.GREEN


def test_ego_arriving_between_min_and_likely_green_end_must_stop() -> None:
    timing = SignalTiming(0.0, (PhaseEvent(Phase.GREEN, min_end_s=3.0, likely_end_s=9.0),))
    assert _case(-100.0, 20.0, timing).ego_stops  # crosses at 5 s: after the min end


def test_capped_trajectory_keeps_a_slow_lead_at_its_top_speed() -> None:
    t = 0.1 * np.arange(101)
    v = np.minimum(16.2 + 8.0 * t, 24.4)  # PW: relaxes to v0 within about a second
    x = -340.0 + np.concatenate([[0.0], np.cumsum(0.05 * (v[:-1] + v[1:]))])
    x_cap, v_cap = capped_trajectory(t, x, v, 16.2)
    assert np.all(v_cap <= 16.2) and x_cap[-1] == pytest.approx(-340.0 + 162.0)
    # without a top speed it still gains speed no faster than a comfortable acceleration
    _, v_free = capped_trajectory(t, x, v, math.inf)
    assert np.all(np.diff(v_free) <= 0.1 * LEAD_ACCEL_MPS2 + 1e-9) and v_free[-1] > 24.0
    steady_x = -100.0 + 10.0 * t
    same_x, _ = capped_trajectory(t, steady_x, np.full(101, 10.0), math.inf)
    assert same_x is steady_x


def test_slow_lead_that_reaches_the_bar_after_the_yellow_makes_the_ego_stop() -> None:
    # platoon-green-to-red: the lead cruises at 16.2 m/s and the PW prediction speeds it to v0
    timing = SignalTiming(
        0.0, (PhaseEvent(Phase.YELLOW, likely_end_s=20.0), PhaseEvent(Phase.RED, likely_end_s=80.0))
    )
    t = 0.1 * np.arange(101)
    ego = _prediction(-480.0, 24.6, None)
    lead_v = np.minimum(16.2 + 8.0 * t, 24.4)
    lead_x = -340.0 + np.concatenate([[0.0], np.cumsum(0.05 * (lead_v[:-1] + lead_v[1:]))])
    pred = TrafficPrediction(
        0.0, 0.1, ego.ego_x_m, ego.ego_v_mps, lead_x, lead_v, np.zeros(101),
        np.array([0.0, 20.0]), np.zeros(1), np.zeros(1),
    )  # fmt: skip
    stage = horizon_stage(480.0)
    n = horizon_steps(stage.horizon_s, 0.2)
    trusting = plan_case(0.0, -480.0, 24.6, 0.0, pred, timing, stage, n, SETTINGS)
    assert trusting.lead_clears and not trusting.ego_stops  # what the raw prediction says
    capped = plan_case(
        0.0, -480.0, 24.6, 0.0, pred, timing, stage, n, SETTINGS, lead_speed_cap_mps=16.2
    )
    assert not capped.lead_clears and capped.ego_stops
    assert np.all(capped.data.gap_max_lb_m <= capped.stop_x_m)  # never pulled over the bar


def test_lead_seen_braking_moves_the_stop_point_back() -> None:
    calm = _case(-120.0, 14.0, RED_LONG, lead=(-80.0, 10.0))
    stage = horizon_stage(120.0)
    n = horizon_steps(stage.horizon_s, 0.2)
    pred = _prediction(-120.0, 14.0, (-80.0, 10.0))
    braking = plan_case(
        0.0, -120.0, 14.0, 0.0, pred, RED_LONG, stage, n, SETTINGS, lead_decel_mps2=2.0
    )
    # braking at 2 m/s^2 from 10 m/s the lead stops 25 m on, at -55 m
    assert braking.stop_x_m == pytest.approx(-55.0 - 2.5 - 0.5 * 2.0 * 1.5**2)
    assert braking.stop_x_m < calm.stop_x_m


def test_spacing_deficit_now_is_relieved_and_fades_out() -> None:
    prm = SETTINGS.params
    t = np.array([0.2, 2.5, 5.0, 8.0])
    # ego 37 m behind a lead at 24.4 m/s: d_min + h_min v = 39.1 m, a 2.1 m deficit
    relief = spacing_relief_m(-213.8, 24.4, -176.8, t, prm)
    deficit = -213.8 + prm.h_min_s * 24.4 - (-176.8 - prm.d_min_m)
    assert relief[0] == pytest.approx(deficit * (1 - 0.2 / 5.0))
    assert relief[1] == pytest.approx(deficit / 2) and relief[2] == relief[3] == 0.0
    assert np.all(spacing_relief_m(-260.0, 24.4, -176.8, t, prm) == 0.0)  # far enough back


def test_ego_behind_a_lead_held_by_the_red_stops_even_if_it_could_not_reach_the_bar() -> None:
    # red for 5 s more: from rest 34 m out the ego cannot reach the bar before it ends, but
    # its lead, standing 28.5 m out, could: the lead has to stop, so the ego stays behind it
    timing = SignalTiming(0.0, (PhaseEvent(Phase.RED, likely_end_s=5.0),))
    case = _case(-34.0, 0.0, timing, lead=(-28.5, 0.0))
    assert not case.lead_clears and case.ego_stops
    assert np.all(case.data.v_ref_mps == 0.0)


def test_max_spacing_never_asks_a_stopping_ego_to_outrun_its_stop_reference() -> None:
    # platoon-green-to-red at t = 29 s: the lead, 0.9 m short of the bar at the red onset,
    # has to stop, but its predicted trajectory rolls on at 16.2 m/s through the bar
    timing = SignalTiming(
        0.0,
        (PhaseEvent(Phase.YELLOW, likely_end_s=4.9), PhaseEvent(Phase.RED, likely_end_s=64.9)),
    )
    case = _case(-169.9, 15.0, timing, lead=(-80.3, 16.2))
    assert case.ego_stops and not case.lead_clears
    assert np.all(np.isfinite(case.data.gap_max_lb_m))  # both stop: the max spacing holds
    assert np.all(case.data.gap_max_lb_m <= case.x_ref_m)
    # the stop reference never speeds up: following it satisfies the bound without accelerating
    assert np.all(np.diff(case.data.v_ref_mps) <= 1e-9) and case.data.v_ref_mps[0] <= 15.0
