"""The checks every registered warner shares (`rlrws.core.gate`): a warning that does not
apply is flagged, never coloured by a decision, and no decision shows a green into a red."""

import dataclasses
import math

import pytest

from rlrws.common.display import GREEN, NO_COLOR, YELLOW
from rlrws.common.types import (
    Phase,
    PhaseEvent,
    SignalTiming,
    VehicleState,
    WarningOutput,
    WarningStatus,
)
from rlrws.core.gate import GatedWarner
from rlrws.core.registry import warner_names, warner_plugin, warner_settings

RED = SignalTiming(0.0, (PhaseEvent(Phase.RED, likely_end_s=30.0),))
GREEN_OF_UNKNOWN_END = SignalTiming(0.0, (PhaseEvent(Phase.GREEN),))
UNKNOWN = SignalTiming(0.0, (PhaseEvent(Phase.UNKNOWN, likely_end_s=30.0),))


def _core(name: str) -> GatedWarner:
    core = warner_plugin(name).build(warner_settings({"algorithm": name}))
    assert isinstance(core, GatedWarner)
    return core


@pytest.mark.parametrize("name", ["rlrws", "baseline"])
@pytest.mark.parametrize(
    ("ego", "timing", "status"),
    [
        (None, RED, WarningStatus.INVALID_INPUT),
        (VehicleState(0.0, math.nan, 20.0), RED, WarningStatus.INVALID_INPUT),
        (VehicleState(0.0, -100.0, -3.0), RED, WarningStatus.INVALID_INPUT),
        (VehicleState(0.0, 5.0, 10.0), RED, WarningStatus.PASSED),
        (VehicleState(-1.0, -5.0, 10.0), RED, WarningStatus.PASSED),  # moved on to now
        (VehicleState(0.0, -100.0, 20.0), None, WarningStatus.NO_SPAT),
        (VehicleState(0.0, -100.0, 20.0), UNKNOWN, WarningStatus.NO_SPAT),
        (VehicleState(0.0, -100.0, 20.0), GREEN_OF_UNKNOWN_END, WarningStatus.NO_SPAT),
    ],
)
def test_every_warner_flags_what_it_cannot_decide(
    name: str, ego: VehicleState | None, timing: SignalTiming | None, status: WarningStatus
) -> None:
    core = _core(name)
    core.observe_signal(timing)
    if ego is not None:
        core.observe_ego(ego)
    core.predict(0.0)
    out = core.warn(0.0)
    assert out.status is status
    assert (out.value, out.advised_accel_mps2, out.solver) == (0.0, 0.0, "none")
    assert (out.color, out.diameter) == (NO_COLOR, 0.0)  # never a green circle
    assert out.algorithm == name
    assert core.diagnostics.reason


def test_both_paper_warners_are_registered() -> None:
    assert {"rlrws", "baseline"} <= set(warner_names())
    assert warner_plugin("rlrws").graded and not warner_plugin("baseline").graded


# --- never advise going into a red: the rule after every decision, for every warner --------

LONG_GREEN = SignalTiming(0.0, (PhaseEvent(Phase.GREEN, likely_end_s=60.0),))
RED_FOR_30_S = SignalTiming(
    0.0, (PhaseEvent(Phase.RED, min_end_s=30.0, max_end_s=30.0), PhaseEvent(Phase.GREEN))
)
WARNERS = ["rlrws", "baseline", "tiny"]


def _any_core(name: str) -> GatedWarner:
    """A registered warner, or the third-party example (tests/plugins), which knows nothing
    of these rules: the gate keeps them for it too."""
    if name == "tiny":
        from plugins.tiny_warner import TinySettings, TinyWarner

        return TinyWarner(TinySettings())
    return _core(name)


def _warn(core: GatedWarner, timing: SignalTiming, ego: VehicleState) -> WarningOutput:
    core.observe_signal(timing)
    core.observe_ego(ego)
    core.predict(0.0)
    return core.warn(0.0)


@pytest.mark.parametrize("name", WARNERS)
def test_no_green_is_shown_from_a_timing_that_forbids_it(name: str) -> None:
    ego = VehicleState(0.0, -100.0, 15.0)
    assert _warn(_any_core(name), LONG_GREEN, ego).color == GREEN  # the plain decision
    core = _any_core(name)
    timing = dataclasses.replace(LONG_GREEN, no_green="preemption active")
    out = _warn(core, timing, ego)
    assert out.status is WarningStatus.OK
    assert out.color not in (GREEN, NO_COLOR) and out.value >= 10.0
    assert out.advised_accel_mps2 <= 0.0
    assert "no_green: preemption active" in core.diagnostics.reason


@pytest.mark.parametrize("name", WARNERS)
@pytest.mark.parametrize("x_m", [-1.0, -40.0])  # at the bar, and at rest in a queue
def test_an_ego_at_rest_before_the_bar_on_red_is_told_to_hold(name: str, x_m: float) -> None:
    core = _any_core(name)
    out = _warn(core, RED_FOR_30_S, VehicleState(0.0, x_m, 0.0))
    assert out.color not in (GREEN, NO_COLOR) and out.advised_accel_mps2 <= 0.0
    if name != "baseline":  # Gelbal's rule warns an ego at rest on red by itself
        assert (out.value, out.color, out.advised_accel_mps2) == (10.0, YELLOW, 0.0)
        assert "hold" in core.diagnostics.reason


def test_an_ego_at_rest_on_green_is_not_held() -> None:
    core = _core("rlrws")
    assert _warn(core, LONG_GREEN, VehicleState(0.0, -1.0, 0.0)).color == GREEN
    assert "hold" not in core.diagnostics.reason


@pytest.mark.parametrize("name", WARNERS)
def test_a_failed_decision_under_a_green_is_not_coloured(
    monkeypatch: pytest.MonkeyPatch, name: str
) -> None:
    core = _any_core(name)

    def broken(*args: object) -> WarningOutput:
        raise RuntimeError("bug")

    monkeypatch.setattr(core, "_decide", broken)
    out = _warn(core, LONG_GREEN, VehicleState(0.0, -100.0, 15.0))
    assert out.status is WarningStatus.FALLBACK
    assert (out.color, out.value, out.advised_accel_mps2) == (NO_COLOR, 0.0, 0.0)
    assert "bug" in core.diagnostics.reason and "not coloured" in core.diagnostics.reason
