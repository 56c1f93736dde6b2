import math

import pytest

from rlrws.baseline.rule import (
    WARNING_VALUE,
    baseline_decision,
    remaining_go_time_s,
)
from rlrws.common.params import BaselineSettings
from rlrws.common.types import Phase, PhaseEvent, SignalTiming, VehicleState

NOW = 100.0
GREEN_THEN_RED = SignalTiming(
    NOW,
    (
        PhaseEvent(Phase.GREEN, likely_end_s=NOW + 5.0),
        PhaseEvent(Phase.YELLOW, likely_end_s=NOW + 8.0),
        PhaseEvent(Phase.RED, likely_end_s=NOW + 40.0),
    ),
)


def test_remaining_time_sums_green_and_yellow() -> None:
    assert remaining_go_time_s(GREEN_THEN_RED, NOW) == pytest.approx(8.0)
    assert remaining_go_time_s(GREEN_THEN_RED, NOW + 6.0) == pytest.approx(2.0)
    assert remaining_go_time_s(GREEN_THEN_RED, NOW + 9.0) == 0.0


def test_remaining_time_without_a_known_end_is_unknown() -> None:
    timing = SignalTiming(NOW, (PhaseEvent(Phase.GREEN),))
    assert remaining_go_time_s(timing, NOW) is None


def test_chain_ending_on_green_assumes_red_after_it() -> None:
    timing = SignalTiming(NOW, (PhaseEvent(Phase.GREEN, min_end_s=NOW + 3.0),))
    assert remaining_go_time_s(timing, NOW) == pytest.approx(3.0)


def test_no_warning_when_the_ego_makes_it_on_green_and_yellow() -> None:
    ego = VehicleState(NOW, -100.0, 20.0)  # 5 s to the bar, 8 s left
    decision = baseline_decision(NOW, ego, GREEN_THEN_RED, BaselineSettings())
    assert not decision.warn
    assert decision.value == 0.0
    assert decision.advised_accel_mps2 == 0.0


def test_step_warning_when_the_ego_cannot_make_it() -> None:
    ego = VehicleState(NOW, -250.0, 20.0)  # 12.5 s to the bar, 8 s left
    decision = baseline_decision(NOW, ego, GREEN_THEN_RED, BaselineSettings(decel_mps2=2.5))
    assert decision.warn
    assert decision.t_veh_s == pytest.approx(12.5)
    assert decision.value == WARNING_VALUE
    assert decision.advised_accel_mps2 == -2.5


def test_red_now_warns_even_a_stopped_ego() -> None:
    red = SignalTiming(NOW, (PhaseEvent(Phase.RED, likely_end_s=NOW + 20.0),))
    decision = baseline_decision(NOW, VehicleState(NOW, -30.0, 0.0), red, BaselineSettings())
    assert decision.warn
    assert math.isinf(decision.t_veh_s)


def test_stopped_ego_is_released_on_green_and_held_on_yellow() -> None:
    stopped = VehicleState(NOW, -3.0, 0.0)
    on_green = baseline_decision(NOW, stopped, GREEN_THEN_RED, BaselineSettings())
    assert not on_green.warn and on_green.value == 0.0  # t_veh is infinite, yet it may go
    on_yellow = baseline_decision(NOW + 6.0, stopped, GREEN_THEN_RED, BaselineSettings())
    assert on_yellow.warn
    creeping = VehicleState(NOW, -3.0, 0.3)
    assert not baseline_decision(NOW, creeping, GREEN_THEN_RED, BaselineSettings()).warn
    rolling = VehicleState(NOW, -200.0, 1.0)  # moving: Gelbal's rule (200 s > 8 s)
    assert baseline_decision(NOW, rolling, GREEN_THEN_RED, BaselineSettings()).warn


def test_settings_reject_unknown_keys() -> None:
    with pytest.raises(ValueError, match="extra"):
        BaselineSettings.model_validate({"decel": 3.0})
