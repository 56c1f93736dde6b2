"""The baseline as a warner core: Gelbal's step behind the shared checks."""

import pytest

from rlrws.baseline.settings import BaselineWarnerSettings
from rlrws.baseline.warner import BASELINE, BaselineWarner
from rlrws.common.display import NO_COLOR, RED
from rlrws.common.types import Phase, PhaseEvent, SignalTiming, VehicleState, WarningStatus

GREEN_YELLOW_RED = SignalTiming(
    0.0,
    (
        PhaseEvent(Phase.GREEN, likely_end_s=4.0),
        PhaseEvent(Phase.YELLOW, likely_end_s=7.0),
        PhaseEvent(Phase.RED, likely_end_s=60.0),
    ),
)


def _warner(timing: SignalTiming = GREEN_YELLOW_RED) -> BaselineWarner:
    warner = BaselineWarner(BaselineWarnerSettings())
    warner.observe_signal(timing)
    return warner


def test_baseline_gives_a_step_warning() -> None:
    warner = _warner()
    warner.observe_ego(VehicleState(0.0, -100.0, 20.0))  # 5 s to the bar, 7 s left
    calm = warner.warn(0.0)
    warner.observe_ego(VehicleState(1.0, -200.0, 20.0))  # 10 s to the bar, 6 s left
    warned = warner.warn(1.0)
    assert (calm.value, calm.color, calm.status) == (0.0, "green", WarningStatus.OK)
    assert (warned.value, warned.color) == (100.0, RED)
    assert warned.advised_accel_mps2 == -3.0
    assert warned.algorithm == "baseline" and warned.plan_u == ()
    assert warner.diagnostics.decision is not None and warner.diagnostics.decision.warn


def test_it_predicts_nothing_and_is_registered_as_a_step_warning() -> None:
    warner = _warner()
    warner.observe_ego(VehicleState(0.0, -100.0, 20.0))
    assert warner.predict(0.0) is None
    assert BASELINE.name == "baseline" and not BASELINE.graded
    assert isinstance(BASELINE.build(BaselineWarnerSettings()), BaselineWarner)


@pytest.mark.parametrize(
    ("phase", "value", "color"), [(Phase.RED, 100.0, RED), (Phase.GREEN, 0.0, NO_COLOR)]
)
def test_an_error_in_the_rule_warns_unless_green_where_it_gives_no_advice(
    monkeypatch: pytest.MonkeyPatch, phase: Phase, value: float, color: str
) -> None:
    import rlrws.baseline.warner as module

    def broken(*args: object) -> None:
        raise RuntimeError("bug")

    monkeypatch.setattr(module, "baseline_decision", broken)
    warner = _warner(SignalTiming(0.0, (PhaseEvent(phase, likely_end_s=30.0),)))
    warner.observe_ego(VehicleState(0.0, -100.0, 20.0))
    out = warner.warn(0.0)
    assert out.status is WarningStatus.FALLBACK and out.value == value
    assert out.color == color  # never a green fallback
    assert out.advised_accel_mps2 == (-3.0 if value else 0.0)
    assert "bug" in warner.diagnostics.reason


def test_a_green_whose_constant_speed_crossing_is_on_red_is_a_warning() -> None:
    """The baseline has no plan: the gate judges its green by the ego at constant speed. A
    SPaT whose likelyTime (10 s, which Gelbal's t_rem reads) lies past its maxEndTime (6 s):
    8 s to the bar at 12.5 m/s is no warning by the rule, but a crossing 2 s after the
    green's latest end."""
    timing = SignalTiming(
        0.0,
        (
            PhaseEvent(Phase.GREEN, max_end_s=6.0, likely_end_s=10.0),
            PhaseEvent(Phase.RED, likely_end_s=60.0),
        ),
    )
    warner = _warner(timing)
    warner.observe_ego(VehicleState(0.0, -100.0, 12.5))
    out = warner.warn(0.0)
    assert warner.diagnostics.decision is not None and not warner.diagnostics.decision.warn
    assert (out.value, out.color, out.advised_accel_mps2) == (100.0, RED, -3.0)
    assert "would enter on red: reaches the bar in 8.0 s" in warner.diagnostics.reason
