"""The warner core end to end: observations in, WarningOutput out, on the real prediction.

The ego's path is scripted (a uniform stop, or its speed kept); the warner in closed loop with
SUMO and the driver is tested in MIL and the rig (tests/hil)."""

import dataclasses
import math
from collections.abc import Callable

import numpy as np
import pytest

from rlrws.bench import STOP_X_M, stopping_state
from rlrws.common.display import NO_COLOR, RED, warning_cue
from rlrws.common.types import (
    Phase,
    PhaseEvent,
    SignalTiming,
    VehicleState,
    WarningOutput,
    WarningStatus,
)
from rlrws.core.registry import UnknownWarnerError, warner_settings
from rlrws.proposed.settings import ProposedSettings
from rlrws.proposed.warner import ProposedWarner

RED_LIGHT = SignalTiming(0.0, (PhaseEvent(Phase.RED, likely_end_s=1000.0),))


def _approach(
    warner: ProposedWarner,
    stop_x_m: float | None,
    lead: Callable[[float], VehicleState] | None = None,
    duration_s: float = 40.0,
) -> list[tuple[VehicleState, WarningOutput]]:
    """The ego from -250 m at 24.6 m/s stopping uniformly at stop_x_m (None: keeping its
    speed), observed every 0.1 s (with `lead`'s state), prediction every 0.2 s, warning every
    1 s: each warning with the ego's state at its time."""
    outputs: list[tuple[VehicleState, WarningOutput]] = []
    for tick in range(round(duration_s * 10)):
        t = tick / 10
        ego = stopping_state(-250.0, 24.6, stop_x_m, t)
        warner.observe_ego(ego)
        if lead is not None:
            warner.observe_lead(lead(t))
            warner.observe_connected((lead(t),))
        if tick % 2 == 0:
            warner.predict(t)
        if tick % 10 == 0:
            outputs.append((ego, warner.warn(t)))
    return outputs


def _warner(timing: SignalTiming | None = RED_LIGHT, **settings: object) -> ProposedWarner:
    warner = ProposedWarner(ProposedSettings.model_validate(settings))
    warner.observe_signal(timing)
    return warner


@pytest.fixture(scope="module")
def follow() -> list[tuple[VehicleState, WarningOutput]]:
    return _approach(_warner(), STOP_X_M)


def test_lone_car_stopping_gently_on_red_is_advised_about_that_braking(follow) -> None:
    assert all(o.status is WarningStatus.OK for _, o in follow)
    moving = [o.advised_accel_mps2 for ego, o in follow if ego.v_mps > 1.0]
    assert len(moving) > 15
    assert np.median(moving) == pytest.approx(-(24.6**2) / (2 * (STOP_X_M + 250.0)), abs=0.05)
    assert min(moving) > -1.5  # SUMO's Krauss ego brakes at 4.5 here


def test_outputs_carry_display_cue_plan_and_solver(follow) -> None:
    first = follow[0][1]
    cue = warning_cue(first.value)
    assert (first.color, first.diameter) == (cue.color, cue.diameter)
    assert first.advised_accel_mps2 == pytest.approx(-first.value / 20.0)
    assert first.solver == "qpoases" and first.solve_ms > 0.0
    assert len(first.plan_u) == 50 and len(first.plan_x_m) == 51
    assert first.spat_stamp_s == 0.0
    assert first.algorithm == "rlrws"


def test_diagnostics_hold_the_prediction_and_the_mpc_case() -> None:
    warner = _warner()
    warner.observe_ego(VehicleState(0.0, -200.0, 20.0))
    prediction = warner.predict(0.0)
    assert prediction is not None
    warner.warn(0.0)
    diag = warner.diagnostics
    assert diag.prediction is prediction
    assert diag.mpc is not None and diag.mpc.case.ego_stops


def test_driver_ignoring_the_warning_gets_a_growing_warning_that_turns_red() -> None:
    outputs = _approach(_warner(), None)
    approach = [o for _, o in outputs if o.status is WarningStatus.OK]
    values = np.array([o.value for o in approach])
    rising = values[: int(np.argmax(values)) + 1]
    assert len(rising) >= 5 and np.all(np.diff(rising) > 0.0)
    assert approach[0].color != RED
    assert rising[-1] > 60.0 and approach[len(rising) - 1].color == RED


@pytest.mark.parametrize(
    ("ego", "status"),
    [
        (VehicleState(0.0, math.nan, 20.0), WarningStatus.INVALID_INPUT),
        (VehicleState(0.0, -100.0, math.inf), WarningStatus.INVALID_INPUT),
        (VehicleState(math.nan, -100.0, 20.0), WarningStatus.INVALID_INPUT),
        (VehicleState(0.0, -100.0, -3.0), WarningStatus.INVALID_INPUT),
        (VehicleState(0.0, 5.0, 10.0), WarningStatus.PASSED),
        (VehicleState(0.0, 0.0, 0.0), WarningStatus.PASSED),
    ],
)
def test_odd_ego_states_are_flagged(ego: VehicleState, status: WarningStatus) -> None:
    warner = _warner()
    warner.observe_ego(ego)
    warner.predict(0.0)
    out = warner.warn(0.0)
    assert out.status is status
    assert out.value == 0.0 and (out.color, out.diameter) == (NO_COLOR, 0.0)  # no circle


def test_no_ego_yet_and_nan_time_are_flagged() -> None:
    warner = _warner()
    assert warner.warn(0.0).status is WarningStatus.INVALID_INPUT
    warner.observe_ego(VehicleState(0.0, -100.0, 20.0))
    assert warner.warn(math.nan).status is WarningStatus.INVALID_INPUT


def test_stopped_ego_before_a_red_gets_a_plan() -> None:
    warner = _warner()
    warner.observe_ego(VehicleState(0.0, -30.0, 0.0))
    warner.predict(0.0)
    out = warner.warn(0.0)
    assert out.status is WarningStatus.OK and out.plan_u
    # no braking needed standing still, but no green at a red light either: hold
    assert (out.value, out.color, out.advised_accel_mps2) == (10.0, "yellow", 0.0)
    assert warner.diagnostics.reason == "ok; hold"


def test_no_spat_yet_is_flagged_not_a_silent_green() -> None:
    warner = _warner(timing=None)
    warner.observe_ego(VehicleState(0.0, -100.0, 20.0))
    out = warner.warn(0.0)
    assert out.status is WarningStatus.NO_SPAT
    assert out.value == 0.0 and (out.color, out.diameter) == (NO_COLOR, 0.0)


@pytest.mark.parametrize(
    "events",
    [
        (PhaseEvent(Phase.GREEN),),  # no end time at all
        (PhaseEvent(Phase.GREEN, likely_end_s=math.nan),),
        (PhaseEvent(Phase.UNKNOWN, likely_end_s=30.0),),
        (PhaseEvent(Phase.RED, likely_end_s=-5.0),),  # every event already over
        (),
    ],
)
def test_spat_with_unknown_times_is_flagged(events: tuple[PhaseEvent, ...]) -> None:
    warner = _warner(SignalTiming(0.0, events))
    warner.observe_ego(VehicleState(0.0, -100.0, 20.0))
    out = warner.warn(0.0)
    assert out.status is WarningStatus.NO_SPAT
    assert out.value == 0.0


@pytest.mark.parametrize(
    "red",
    [
        PhaseEvent(Phase.RED),
        # as deployments send it: minEndTime at the SPaT's stamp (t = 0), no maxEndTime
        PhaseEvent(Phase.RED, min_end_s=0.0),
    ],
)
def test_red_of_unknown_end_is_a_red_that_lasts_and_says_so(red: PhaseEvent) -> None:
    warner = _warner(SignalTiming(0.0, (red,)))
    warner.observe_ego(VehicleState(0.0, -100.0, 20.0))
    warner.predict(0.0)
    out = warner.warn(0.0)
    assert out.status is WarningStatus.OK  # it applies: a stop cue a display shows
    assert out.value > 10.0  # 20 m/s, 97.5 m to the stop point: about 2 m/s^2
    assert out.advised_accel_mps2 < 0.0
    assert "unknown end" in warner.diagnostics.reason


def test_error_inside_the_algorithm_becomes_a_fallback(monkeypatch: pytest.MonkeyPatch) -> None:
    warner = _warner()
    warner.observe_ego(VehicleState(0.0, -100.0, 20.0))

    def broken(*args: object, **kwargs: object) -> None:
        raise RuntimeError("bug")

    monkeypatch.setattr(warner._mpc, "solve", broken)
    out = warner.warn(0.0)
    assert out.status is WarningStatus.FALLBACK
    assert out.value > 10.0
    assert "bug" in warner.diagnostics.reason


def test_connected_vehicles_older_than_a_second_are_dropped(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    warner = _warner()
    seen: list[list[VehicleState]] = []
    original = warner._predictor.update

    def spy(now_s, ego, lead, connected, signal) -> None:
        seen.append(list(connected))
        original(now_s, ego, lead, connected, signal)

    monkeypatch.setattr(warner._predictor, "update", spy)
    fresh, stale = VehicleState(9.5, -50.0, 15.0), VehicleState(8.5, -80.0, 15.0)
    warner.observe_ego(VehicleState(10.0, -150.0, 20.0))
    warner.observe_connected((fresh, stale, VehicleState(10.0, math.nan, 1.0)))
    warner.predict(10.0)
    assert seen == [[fresh]]


def test_settings_reject_unknown_keys_and_algorithms() -> None:
    with pytest.raises(ValueError, match="extra"):
        ProposedSettings.model_validate({"algo": "rlrws"})
    with pytest.raises(UnknownWarnerError, match="magic"):
        warner_settings({"algorithm": "magic"})
    with pytest.raises(ValueError, match="qp_backend"):
        warner_settings({"mpc": {"qp_backend": "gurobi"}})
    with pytest.raises(ValueError, match="baseline"):  # the baseline's table, not this one's
        warner_settings({"baseline": {"decel_mps2": 2.0}})


def test_ego_behind_a_lead_that_stops_for_the_red_is_told_to_brake_as_it_does() -> None:
    # lead 40 m ahead stops 2.5 m before the bar; the ego, braking alike, 40 m behind it
    def lead_at(t: float) -> VehicleState:
        return stopping_state(-210.0, 24.6, STOP_X_M, t)

    outputs = _approach(_warner(), STOP_X_M - 40.0, lead=lead_at, duration_s=30.0)
    assert all(o.status is WarningStatus.OK for _, o in outputs)
    moving = [o.advised_accel_mps2 for ego, o in outputs if ego.v_mps > 1.0]
    assert len(moving) > 15 and max(moving) < 0.0
    assert min(moving) > -2.0  # the lead itself brakes at 1.46 m/s^2


def test_non_finite_prediction_is_not_used(monkeypatch: pytest.MonkeyPatch) -> None:
    warner = _warner()
    ego = VehicleState(0.0, -150.0, 20.0)
    warner.observe_ego(ego)
    good = warner.predict(0.0)
    assert good is not None
    broken = dataclasses.replace(good, ego_x_m=np.full_like(good.ego_x_m, math.nan))
    monkeypatch.setattr(warner._predictor, "predict", lambda *a, **k: broken)
    warner.predict(0.0)
    out = warner.warn(0.0)
    assert out.status is WarningStatus.OK and math.isfinite(out.value) and out.value > 10.0
    assert warner.diagnostics.prediction is None


def test_predictor_failure_is_recorded_and_the_warning_goes_on(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    warner = _warner()
    warner.observe_ego(VehicleState(0.0, -150.0, 20.0))

    def singular(*args: object, **kwargs: object) -> None:
        raise np.linalg.LinAlgError("covariance not positive definite")

    monkeypatch.setattr(warner._predictor, "update", singular)
    assert warner.predict(0.0) is None
    assert "positive definite" in (warner.prediction_error or "")
    assert warner.warn(0.0).status is WarningStatus.OK


def _braking_for_an_unseen_queue(t: float) -> VehicleState:
    """From -100 m at 10 m/s braking at 0.67 m/s^2 for 3 s, then at 3 m/s^2 to a stop 62 m
    before the bar, behind cars the warner does not see (road-red-queue's driver)."""
    if t <= 3.0:
        return VehicleState(t, -100.0 + 10.0 * t - 0.335 * t * t, 10.0 - 0.67 * t, -0.67)
    x3, v3 = -100.0 + 30.0 - 0.335 * 9.0, 10.0 - 0.67 * 3.0
    dt = min(t - 3.0, v3 / 3.0)
    v = max(v3 - 3.0 * dt, 0.0)
    return VehicleState(t, x3 + v3 * dt - 1.5 * dt * dt, v, -3.0 if v > 0.0 else 0.0)


@pytest.mark.parametrize("floor", [True, False])
def test_no_green_while_the_ego_has_to_stop_for_the_red(floor: bool) -> None:
    """Red for 25 s: every warning to the moving ego is yellow with the floor; without it
    (the paper's formulation) the MPC shows green all the way (10 m/s 100 m out needs only
    0.51 m/s^2, and 4.99 m/s 64 m out after the hard braking 0.2)."""
    red = SignalTiming(0.0, (PhaseEvent(Phase.RED, likely_end_s=25.0), PhaseEvent(Phase.GREEN)))
    warner = _warner(red, mpc={"stop_warning_floor": floor})
    shown = []
    for tick in range(100):
        t = tick / 10
        ego = _braking_for_an_unseen_queue(t)
        warner.observe_ego(ego)
        if tick % 2 == 0:
            warner.predict(t)
        if tick % 10 == 0:
            out = warner.warn(t)
            assert warner.diagnostics.mpc is not None and warner.diagnostics.mpc.case.ego_stops
            shown.append((ego.v_mps, out))
    moving = [out for v, out in shown if v > 0.5]
    assert len(moving) == 6 and all(o.status is WarningStatus.OK for o in moving)
    if floor:
        assert [o.color for o in moving] == ["yellow"] * 6
        assert all(o.value == pytest.approx(10.0) and o.advised_accel_mps2 < 0 for o in moving)
    else:
        assert [o.color for o in moving] == ["green"] * 6
    stopped = [out for v, out in shown if v == 0.0]
    assert len(stopped) == 4  # at rest 62 m before the bar on red: hold, never a green circle
    assert all((o.value, o.color, o.advised_accel_mps2) == (10.0, "yellow", 0.0) for o in stopped)
    assert "hold" in warner.diagnostics.reason


def test_error_fallback_under_a_red_is_a_warning(monkeypatch: pytest.MonkeyPatch) -> None:
    """8 m/s, 90 m before a red: the braking to stop is 0.37 m/s^2, shown at least yellow."""
    warner = _warner()
    warner.observe_ego(VehicleState(0.0, -90.0, 8.0))

    def broken(*args: object, **kwargs: object) -> None:
        raise RuntimeError("bug")

    monkeypatch.setattr(warner._mpc, "solve", broken)
    out = warner.warn(0.0)
    assert out.status is WarningStatus.FALLBACK
    assert out.value == pytest.approx(10.0) and out.color == "yellow"


# A nominal field stream: green ending in 4 s, then red; the ego 87 m out at 13 m/s. The
# first decision was green with +1 m/s^2, the warner's own plan reaching the bar 1.6 s into
# the red (the prediction relaxes the ego to the free-flow speed, so the case logic had it
# clear the bar before the red).
FIELD_GREEN_ENDING = SignalTiming(
    0.0,
    (
        PhaseEvent(Phase.GREEN, min_end_s=5.0, max_end_s=5.0),
        PhaseEvent(Phase.RED, min_end_s=30.0, max_end_s=30.0),
        PhaseEvent(Phase.GREEN),
    ),
)


def _first_field_decision(warner: ProposedWarner) -> WarningOutput:
    """The ego at 13 m/s observed for a second (prediction every 0.2 s), 87 m out at 1 s."""
    for tick in range(6):
        t = tick / 5
        warner.observe_ego(VehicleState(t, -87.0 - 13.0 * (1.0 - t), 13.0))
        warner.predict(t)
    return warner.warn(1.0)


def test_no_green_nor_acceleration_for_a_plan_into_the_red() -> None:
    """The MPC re-plans the pass it cannot make as a stop (`replan_late_pass`)."""
    warner = _warner(FIELD_GREEN_ENDING)
    out = _first_field_decision(warner)
    assert out.status is WarningStatus.OK
    assert out.color == "yellow" and out.advised_accel_mps2 < 0.0
    assert max(out.plan_x_m) < 0.0  # a stop before the bar
    assert "pass re-planned as a stop" in warner.diagnostics.reason


def test_the_gate_refuses_the_green_where_the_mpc_still_plans_into_the_red() -> None:
    """Without the re-plan the MPC plans the pass into the red; the gate's rule raises the
    decision to the yellow band's start and says why."""
    warner = _warner(FIELD_GREEN_ENDING, mpc={"replan_late_pass": False})
    out = _first_field_decision(warner)
    assert out.plan_u[0] == pytest.approx(-20.0)  # the plan: +1 m/s^2 ...
    crossing_s = out.plan_t_s[int(np.argmax(np.asarray(out.plan_x_m) >= 0.0))]
    assert crossing_s > 5.0  # ... reaching the bar after the green's latest end
    assert (out.value, out.color) == (pytest.approx(10.0), "yellow")
    assert out.advised_accel_mps2 == pytest.approx(-0.5)
    assert "would enter on red" in warner.diagnostics.reason


def test_an_ego_at_the_bar_on_red_whose_solves_fail_is_never_shown_green(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """The field case: the QP infeasible near the bar, the fallback green three times, and
    the car ran the red. Creeping to the bar and then at rest, every decision is a warning
    (the fallback's stop value at least yellow; at rest, hold)."""
    from rlrws.mpc.problem import MpcProblem

    real = MpcProblem.solve

    def infeasible(self: MpcProblem, *args: object, **kwargs: object) -> object:
        return dataclasses.replace(real(self, *args, **kwargs), success=False, status="Infeasible")

    monkeypatch.setattr(MpcProblem, "solve", infeasible)
    warner = _warner(SignalTiming(0.0, (PhaseEvent(Phase.RED, likely_end_s=30.0),)))
    shown = []
    for tick in range(50):
        t = tick / 10
        v = max(0.6 - 0.15 * t, 0.0)
        warner.observe_ego(VehicleState(t, -4.0 + 0.6 * t - 0.075 * t * t if v else -2.8, v))
        if tick % 2 == 0:
            warner.predict(t)
        if tick % 10 == 0:
            shown.append((warner.warn(t), warner.diagnostics.reason))
    assert all(out.status is WarningStatus.FALLBACK for out, _ in shown)
    assert [out.color for out, _ in shown] == ["yellow"] * 5
    assert all(out.advised_accel_mps2 <= 0.0 for out, _ in shown)
    assert all("Infeasible" in reason for _, reason in shown)
