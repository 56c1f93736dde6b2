"""The shell reads SPaT timing as deployments send it (docs/protocol.md, "Timing as the warner
reads it"): a red of unknown end warned for all the way to the bar, a controller not running
normally or contradicting end times degraded, preemption no green, a lane without a signal
group no signal, a lagging deployment advised on with its lag taken off the timing."""

from __future__ import annotations

import pytest
from support.warner_inputs import (
    STILL_FIXES,
    RecordingCore,
    bsm_frame,
    map_frame,
    shell,
    spat_frame,
    spat_of,
    tm_at,
    to_clock_s,
    utc_at,
)

from rlrws.app.freshness import StalenessSettings
from rlrws.app.shell import WarnerShell
from rlrws.common.display import NO_COLOR
from rlrws.common.types import Phase, WarningStatus
from rlrws.core.registry import warner_plugin, warner_settings
from rlrws.j2735 import IntersectionStatus, MovementEvent, MovementPhaseState

RED = MovementPhaseState.STOP_AND_REMAIN
GREEN = MovementPhaseState.PROTECTED_MOVEMENT_ALLOWED


def _unknown_end_red(now_s: float) -> bytes:
    """As several deployments send a red: minEndTime at the SPaT's own stamp, no max."""
    return spat_of(now_s, [MovementEvent(RED, min_end=tm_at(now_s))])


def test_a_red_of_unknown_end_gives_stop_warnings_all_the_way_to_the_bar() -> None:
    """The real core, fed an approach at 12 m/s from 110 m: every decision before the bar
    advises the stop (status ok, stop-coloured, braking), and says the end is unknown."""
    core = warner_plugin("rlrws").build(warner_settings({"algorithm": "rlrws"}))
    s = WarnerShell(
        core, "rlrws", StalenessSettings(), utc_at, to_clock_s, plausibility=STILL_FIXES
    )
    x_m, v_mps, t_s, decisions = 100.0, 12.0, 0.0, []
    while x_m > 12.0:  # the bar is 10 m south of the reference
        s.on_v2x(map_frame(), t_s)
        s.on_v2x(_unknown_end_red(t_s), t_s)
        s.on_gnss(bsm_frame(x_m, v_mps), t_s)
        s.predict(t_s)
        if round(t_s, 6) == round(t_s):
            decisions.append(s.warn(t_s))
        x_m -= v_mps * 0.2
        v_mps = max(2.0, v_mps - 0.4)  # the driver brakes
        t_s = round(t_s + 0.2, 6)
    assert len(decisions) >= 5
    for cycle in decisions:
        out = cycle.output
        assert out.status is WarningStatus.OK, cycle.reason
        assert out.color in ("yellow", "red") and out.advised_accel_mps2 < 0.0, cycle.reason
        assert "unknown end" in cycle.reason


def _fed(s: WarnerShell, spat: bytes, now_s: float = 1.0) -> None:
    s.on_v2x(map_frame(), now_s)
    s.on_v2x(spat, now_s)
    s.on_gnss(bsm_frame(110.0, 12.0), now_s)
    s.predict(now_s)


def test_the_unknown_end_red_reaches_the_core_as_a_red_that_lasts() -> None:
    core = RecordingCore()
    s = shell(core)
    _fed(s, _unknown_end_red(1.0))
    timing = core.signals[-1]
    assert timing is not None and timing.phase_at(1000.0) is Phase.RED
    assert s.warn(1.0).output.status is WarningStatus.OK  # not degraded: timing is there


@pytest.mark.parametrize(
    ("status", "named"),
    [
        (IntersectionStatus.FAILURE_FLASH, "failureFlash"),
        (IntersectionStatus.MANUAL_CONTROL_IS_ENABLED, "manualControlIsEnabled"),
        (IntersectionStatus.STOP_TIME_IS_ACTIVATED, "stopTimeIsActivated"),
        (IntersectionStatus.OFF, "off"),
    ],
)
def test_a_controller_not_running_normally_degrades_with_the_flag_named(
    status: IntersectionStatus, named: str
) -> None:
    s = shell()
    _fed(s, spat_of(1.0, [MovementEvent(GREEN, min_end=tm_at(9.0))], status=status))
    cycle = s.warn(1.0)
    assert cycle.output.status is WarningStatus.DEGRADED and cycle.output.color == NO_COLOR
    assert named in cycle.reason


@pytest.mark.parametrize(
    "status", [IntersectionStatus.PREEMPT_IS_ACTIVE, IntersectionStatus.SIGNAL_PRIORITY_IS_ACTIVE]
)
def test_preemption_or_priority_sets_no_green_on_the_timing(status: IntersectionStatus) -> None:
    core = RecordingCore()
    s = shell(core)
    _fed(s, spat_of(1.0, [MovementEvent(GREEN, min_end=tm_at(9.0))], status=status))
    timing = core.signals[-1]
    assert timing is not None and timing.no_green is not None
    assert "may cut any phase short" in timing.no_green
    _fed(s, spat_frame(1.2, red_end_s=9.0), 1.2)  # status clear again
    assert core.signals[-1] is not None and core.signals[-1].no_green is None


def test_min_end_after_max_end_degrades_naming_the_group_and_the_times() -> None:
    s = shell()
    _fed(s, spat_of(1.0, [MovementEvent(GREEN, min_end=tm_at(9.0), max_end=tm_at(6.0))]))
    cycle = s.warn(1.0)
    assert cycle.output.status is WarningStatus.DEGRADED and cycle.output.color == NO_COLOR
    assert "signal group 2" in cycle.reason and "minEndTime 12:00:04.0" in cycle.reason
    assert "maxEndTime 12:00:01.0" in cycle.reason


def test_a_lane_whose_connection_has_signal_group_0_has_no_signal_to_warn_for() -> None:
    """Group 0 (J2735 "not available") is not demanded of the SPaT (no degraded run), and the
    ego on that lane gets no advice, saying why."""
    core = RecordingCore()
    s = shell(core)
    s.on_v2x(map_frame(signal_group=0), 1.0)
    s.on_v2x(spat_frame(1.0, red_end_s=9.0), 1.0)
    s.on_gnss(bsm_frame(110.0, 12.0), 1.0)
    s.predict(1.0)
    cycle = s.warn(1.0)
    assert cycle.output.status is WarningStatus.NO_SPAT and cycle.output.color == NO_COLOR
    assert "no signal group" in cycle.reason and "not available" in cycle.reason
    assert core.warned == []


def test_a_deployments_lag_is_advised_on_conservatively_and_said() -> None:
    """SPaTs arriving 0.65 s after their stamps (a real C-V2X capture: 0.59-0.70 s): advice,
    the red's end taken 0.15 s later, the reason and diagnostics saying so."""
    core = RecordingCore()
    s = shell(core)
    for k in range(10):
        t_s = 1.0 + 0.1 * k
        s.on_v2x(map_frame(), t_s)
        event = MovementEvent(RED, min_end=tm_at(9.0), max_end=tm_at(9.0), likely_time=tm_at(9.0))
        s.on_v2x(spat_of(t_s, [event], stamped_s=t_s - 0.65), t_s)
        s.on_gnss(bsm_frame(110.0, 12.0), t_s)
        s.predict(t_s)
    cycle = s.warn(1.9)
    assert cycle.output.status is WarningStatus.OK, cycle.reason
    assert "0.65 s late on arrival" in cycle.reason
    assert cycle.diagnostics["spat_lag_s"] == pytest.approx(0.65, abs=1e-3)
    timing = core.signals[-1]
    assert timing is not None and timing.caveat is not None
    assert timing.events[0].end_s() == pytest.approx(9.15)


def test_a_nominal_lag_leaves_the_timing_as_sent() -> None:
    core = RecordingCore()
    s = shell(core)
    event = MovementEvent(RED, min_end=tm_at(9.0), max_end=tm_at(9.0), likely_time=tm_at(9.0))
    _fed(s, spat_of(1.0, [event], stamped_s=0.85))  # the rig's 0.15 s link
    timing = core.signals[-1]
    assert timing is not None and timing.caveat is None
    assert timing.events[0].end_s() == pytest.approx(9.0)
    assert "late on arrival" not in s.warn(1.0).reason


def test_a_lag_beyond_the_bound_degrades() -> None:
    s = shell()
    event = MovementEvent(RED, min_end=tm_at(9.0), max_end=tm_at(9.0))
    _fed(s, spat_of(1.0, [event], stamped_s=-0.2))  # 1.2 s
    cycle = s.warn(1.0)
    assert cycle.output.status is WarningStatus.DEGRADED and "lag bound" in cycle.reason
