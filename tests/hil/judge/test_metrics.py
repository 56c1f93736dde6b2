"""Metric definitions on hand-built trajectories whose answers are known."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from pydantic import ValidationError
from support.judged_rows import braking_rows, constant_speed_rows, judge_rows
from support.received import received

from hil.judge.metrics import (
    REALTIME_CHECKS,
    MetricsSettings,
    RunInfo,
    compute_metrics,
    compute_timing,
    dumps_json,
    evaluate_acceptance,
    read_metrics,
    run_checks,
    shadow_metrics,
    shown_rows,
    write_json,
)
from hil.scenarios.model import Check
from hil.sim.trajectory import TrajectoryRow
from hil.sim.warning import ReceivedWarning
from rlrws.bus.envelope import Envelope
from rlrws.common.types import Phase, WarningStatus
from rlrws.messages.truth import SignalGroupTruth
from rlrws.messages.warning import WarningMessage

ISSUE_KEYS = {
    "scenario", "warner", "driver", "mode", "seed", "red_light_violation", "collision",
    "stopped_before_bar", "stop_gap_m", "peak_decel_mps2", "peak_jerk_mps3",
    "min_time_headway_s", "min_ttc_s", "warning_max", "warning_color_changes",
    "first_warning_lead_s", "spat_age_ms_p50", "cycle_ms_p50", "cycle_ms_p99",
    "deadline_misses",
}  # fmt: skip


def _metrics(
    rows: list[TrajectoryRow],
    warnings: list[ReceivedWarning] | None = None,
    info: RunInfo | None = None,
    settings: MetricsSettings | None = None,
) -> dict[str, Any]:
    return compute_metrics(rows, warnings or [], judge_rows(rows), info or INFO, settings)


def _warning(t: float, value: float, color: str, stamp: float | None = None) -> ReceivedWarning:
    return received(t, value, color, "ok", stamp, solve_ms=5.0 + t)


INFO = RunInfo("single-red", "rlrws", "compliant", "lockstep", 7)


def test_issue_keys_present_and_kinematics() -> None:
    rows = braking_rows()
    m = _metrics(rows, [])
    assert set(m) >= ISSUE_KEYS
    assert m["peak_decel_mps2"] == pytest.approx(2.0)
    # jerk: 0 -> -2 m/s^2 in one 0.1 s step
    assert m["peak_jerk_mps3"] == pytest.approx(20.0)
    assert m["stopped_before_bar"] is True
    assert m["stop_gap_m"] == pytest.approx(-rows[-1].x_m, abs=1e-4)
    assert m["min_time_headway_s"] is None and m["min_ttc_s"] is None and not m["has_lead"]
    assert m["warning_max"] is None and m["first_warning_lead_s"] is None
    assert (m["scenario"], m["warner"], m["seed"]) == ("single-red", "rlrws", 7)


def test_never_slowing_ego_has_zero_decel_and_no_stop() -> None:
    rows = [TrajectoryRow(k * 0.1, -10.0 + 2.0 * k, 20.0, 0.5, "R") for k in range(20)]
    m = _metrics(rows, [])
    assert m["peak_decel_mps2"] == 0.0
    assert m["stopped_before_bar"] is False and m["stop_gap_m"] is None
    assert m["red_light_violation"] is True
    on_green = [TrajectoryRow(r.t_s, r.x_m, r.v_mps, r.a_mps2, "G") for r in rows]
    assert _metrics(on_green)["red_light_violation"] is False


def test_headway_and_ttc_with_a_lead() -> None:
    m = _metrics(braking_rows(lead=True), [])
    # gap 30 m at 20 m/s (t < 1 s): headway 1.5 s, TTC 30 / 10 = 3 s; both only grow later
    assert m["min_time_headway_s"] == pytest.approx(1.5)
    assert m["min_ttc_s"] == pytest.approx(3.0)
    assert m["has_lead"] is True


def test_warning_metrics() -> None:
    warnings = [
        _warning(0.0, 0.0, "green"),  # no SPaT yet
        _warning(1.0, 5.0, "green", stamp=0.95),
        _warning(2.0, 30.0, "yellow", stamp=1.9),
        _warning(3.0, 70.0, "red", stamp=2.8),
        _warning(4.0, 40.0, "yellow", stamp=3.9),
    ]
    m = _metrics(braking_rows(), list(reversed(warnings)))
    assert m["warning_max"] == 70.0
    assert m["warning_color_changes"] == 3
    assert m["first_warning_t_s"] == 2.0
    assert m["first_spat_t_s"] == 1.0
    assert m["first_warning_after_spat_s"] == 1.0
    # the ego comes to rest at t = 11.0 s (the first step at v <= 0.1 m/s is 10.9 or 11.0)
    assert m["first_warning_lead_s"] == pytest.approx(9.0, abs=0.11)
    # ages 50, 100, 200, 100 ms -> median 100
    assert m["spat_age_ms_p50"] == pytest.approx(100.0)
    assert m["warning_count"] == 5


def test_bar_arrival_is_the_reference_when_the_ego_does_not_stop() -> None:
    rows = [TrajectoryRow(k * 0.1, -20.0 + 2.0 * k, 20.0, 0.0, "R") for k in range(20)]
    m = _metrics(rows, [_warning(0.5, 100.0, "red", 0.4)])
    assert m["first_warning_lead_s"] == pytest.approx(0.5)  # x reaches 0 at t = 1.0


def test_lockstep_metrics_hold_no_timing_realtime_do() -> None:
    warnings = [_warning(float(k), 20.0, "yellow", k - 0.1) for k in range(5)]
    lock = _metrics(braking_rows(), warnings)
    assert lock["cycle_ms_p50"] is None and lock["deadline_misses"] is None
    rt_info = RunInfo("single-red", "rlrws", "compliant", "realtime", 7)
    settings = MetricsSettings(cycle_deadline_ms=7.5)
    rt = _metrics(braking_rows(), warnings, rt_info, settings)
    assert rt["cycle_ms_p50"] == pytest.approx(7.0)
    assert rt["deadline_misses"] == 2  # 8 and 9 ms
    timing = compute_timing(warnings, settings)
    assert timing["cycles"] == 5 and timing["cycle_ms_max"] == 9.0
    assert timing["cycle_ms_p99"] == pytest.approx(8.96)


def test_the_warning_age_at_the_driver_counts_the_steps_without_a_fresh_warning() -> None:
    """Ages of a warner that warns every second and then stalls: 0.0-0.9 s, then 5 s
    without a warning; the steps over 1.5 s are late, the ones before the first warning are
    not counted."""
    rows = braking_rows()
    normal = [0.1 * (k % 10) for k in range(100)]
    stalled = [1.0 + 0.1 * k for k in range(50)]  # 1.0 .. 5.9 s
    ages = [None, None, *normal, *stalled]
    m = compute_metrics(rows, [], judge_rows(rows), INFO, None, ages)
    assert m["late_warnings"] == sum(1 for a in stalled if a > 1.5) == 44
    assert m["warning_age_ms_p99"] == pytest.approx(
        1000 * float(np.percentile(normal + stalled, 99))
    )
    fresh = compute_metrics(rows, [], judge_rows(rows), INFO, None, [None, *normal])
    assert fresh["late_warnings"] == 0 and fresh["warning_age_ms_p99"] == pytest.approx(900.0)
    never = compute_metrics(rows, [], judge_rows(rows), INFO, None, [None, None])
    assert never["late_warnings"] == 0 and never["warning_age_ms_p99"] is None
    unmeasured = _metrics(rows)
    assert unmeasured["late_warnings"] is None and unmeasured["warning_age_ms_p99"] is None


def test_a_realtime_run_is_also_judged_on_the_warning_s_age() -> None:
    own = Check(name="mine", metric="late_warnings", op="<=", limit=3)
    assert run_checks([own], realtime_warner=False) == (own,)
    checks = run_checks([own], realtime_warner=True)
    assert checks[0] == own  # the scenario's own check on late_warnings replaces the default
    assert [c.metric for c in checks[1:]] == ["warning_age_ms_p99"]
    stalled = {"late_warnings": 44, "warning_age_ms_p99": 5800.0}
    verdict = evaluate_acceptance(stalled, run_checks([], realtime_warner=True))
    assert not verdict["passed"]
    assert [c["metric"] for c in verdict["checks"]] == [c.metric for c in REALTIME_CHECKS]
    assert evaluate_acceptance({"late_warnings": 0, "warning_age_ms_p99": 1010.0}, REALTIME_CHECKS)[
        "passed"
    ]


def test_metrics_json_is_deterministic_and_sorted(tmp_path: Path) -> None:
    def once(name: str) -> bytes:
        warnings = [_warning(1.0 / 3.0, 33.333333333, "yellow", 0.1)]
        m = _metrics(braking_rows(lead=True), warnings)
        write_json(tmp_path / name, m)
        return (tmp_path / name).read_bytes()

    a = once("a.json")
    assert a == once("b.json")
    data = json.loads(a)
    assert list(data) == sorted(data)
    assert data["warning_max"] == 33.3333  # fixed decimals
    assert read_metrics(tmp_path / "a.json")["scenario"] == "single-red"


def test_bad_inputs_give_clear_errors(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="no rows"):
        compute_metrics([], [], judge_rows(braking_rows()), INFO)
    with pytest.raises(ValueError, match="warning value not finite at t_s=1.0"):
        _metrics(braking_rows(), [_warning(1.0, float("nan"), "?")])
    with pytest.raises(ValueError, match="JSON cannot carry"):
        dumps_json({"x": float("inf")})
    with pytest.raises(ValueError, match="no such metrics file"):
        read_metrics(tmp_path / "none.json")
    (tmp_path / "bad.json").write_text("{")
    with pytest.raises(ValueError, match="not JSON"):
        read_metrics(tmp_path / "bad.json")
    with pytest.raises(ValidationError):
        MetricsSettings(stoped_speed_mps=1.0)  # type: ignore[call-arg]


def test_acceptance() -> None:
    m = _metrics(braking_rows(), [])
    m["timing"] = {"cycle_ms_p99": 12.0}
    checks = [
        Check(name="no violation", metric="red_light_violation", op="==", limit=False),
        Check(name="gentle", metric="peak_decel_mps2", op="<=", limit=1.25),
        Check(name="headway", metric="min_time_headway_s", op=">", limit=1.0),
        Check(name="fast", metric="timing.cycle_ms_p99", op="<", limit=50.0),
    ]
    acc = evaluate_acceptance(m, checks)
    assert [c["passed"] for c in acc["checks"]] == [True, False, False, True]
    assert acc["checks"][1]["value"] == 2.0 and acc["checks"][1]["limit"] == 1.25
    assert acc["checks"][2]["value"] is None  # no lead: not applicable, not shown
    assert acc["passed"] is False
    assert evaluate_acceptance(m, checks[:1])["passed"] is True


def test_unknown_metric_fails_its_check_with_the_name() -> None:
    m = _metrics(braking_rows(), [])
    acc = evaluate_acceptance(m, [Check(name="x", metric="violation", op="==", limit=False)])
    assert acc["passed"] is False
    assert acc["checks"][0]["error"] == "no metric 'violation' in metrics.json"


def test_every_builtin_scenario_check_names_a_metric() -> None:
    from hil.scenarios.loader import BUILTIN_SCENARIOS, load_scenario

    m = _metrics(braking_rows(lead=True), [])
    unknown = {
        (name, c.metric)
        for name in BUILTIN_SCENARIOS
        for c in load_scenario(name).acceptance
        if "error" in evaluate_acceptance(m, [c])["checks"][0]
    }
    assert not unknown, f"scenario checks name metrics that metrics.json does not have: {unknown}"


def test_record_from_a_warning_sample() -> None:
    from rlrws.app.output import no_advice

    out = no_advice(1.5, WarningStatus.NO_SPAT, "mpc", None)
    sample = json.loads(WarningMessage.from_output(out, "x", {}, {}, {}, True).to_json_bytes())
    meta = Envelope("rlrws-warner", 3, created_s=1.5, deliver_at_s=1.65)
    rec = ReceivedWarning.from_message(WarningMessage.from_dict(sample), meta)
    assert rec == received(
        1.5,
        0.0,
        "none",
        "no_spat",
        advised_accel_mps2=0.0,
        algorithm="mpc",
        arrived_s=1.65,
        reason="x",  # the message's reason, and its diameter (none: 0)
    )
    assert not rec.solved
    arrived = ReceivedWarning.from_message(
        WarningMessage.from_dict(sample), replace(meta, arrived_s=1.7)
    )
    assert arrived.arrived_s == 1.7  # the rig's clock on arrival, else the delivery time
    with pytest.raises(ValueError, match="value"):
        WarningMessage.from_dict({k: v for k, v in sample.items() if k != "value"})
    with pytest.raises(ValueError, match="value"):
        WarningMessage.from_dict({**sample, "t_s": 1.0, "value": None})


def test_no_advice_decisions_are_not_cycles_nor_colour_changes() -> None:
    warnings = [
        received(0.0, 0.0, "none", "no_spat", None, 0.0),
        received(1.0, 5.0, "green", "ok", 0.9, 10.0),
        received(2.0, 0.0, "none", "degraded", 0.9, 0.0),
        received(3.0, 6.0, "green", "ok", 2.9, 20.0),
    ]
    timing = compute_timing(warnings)
    assert timing["cycles"] == 2 and timing["cycle_ms_p50"] == 15.0
    m = _metrics(braking_rows(), warnings)
    assert m["warning_color_changes"] == 0 and m["warning_max"] == 6.0
    only_no_advice = _metrics(braking_rows(), [warnings[0], warnings[2]])
    assert only_no_advice["warning_max"] is None and only_no_advice["first_warning_t_s"] is None
    # a warner's degraded warning between two cycles (an alarm) is neither a cycle nor a
    # change or flip-flop of colour: green, none, green is no change at all
    alarm = received(1.4, 0.0, "none", "degraded", 0.9, 0.0)
    with_alarm = sorted([*warnings, alarm], key=lambda w: w.t_s)
    assert compute_timing(with_alarm)["cycles"] == 2
    m = _metrics(braking_rows(), with_alarm)
    assert m["warning_color_changes"] == 0 and m["warning_quality"]["flip_flops"] == 0
    assert m["warning_count"] == 5 and m["warning_quality"]["degraded_share"] == 0.4


def test_warning_quality_is_scored_on_the_oracles_need_and_checks_name_it() -> None:
    from dataclasses import replace

    from hil.world.reference import EGO_LEG

    rows = braking_rows()
    red = SignalGroupTruth(state=Phase.RED, min_end_s=60.0, max_end_s=60.0, likely_end_s=60.0)
    verdict = judge_rows(rows, {EGO_LEG.signal_group: red})
    shown = [replace(r, u=-5.0, color="green") for r in rows]  # accelerate, on a red
    m = compute_metrics(shown, [_warning(0.0, -5.0, "green")], verdict, INFO)
    q = m["warning_quality"]
    assert q["stop_needed"] and q["missed"] and q["lead_time_s"] is None
    assert q["accel_advice_when_stop_needed_s"] == pytest.approx(11.0, abs=0.15)
    assert q["false_green_s"] == pytest.approx(10.0, abs=0.15)  # faster than 2 m/s to t = 10 s
    checks = [
        Check(name="flips", metric="warning_quality.flip_flops", op="<=", limit=1),
        Check(name="warned", metric="warning_quality.missed", op="==", limit=False),
    ]
    assert [c["passed"] for c in evaluate_acceptance(m, checks)["checks"]] == [True, False]


def test_shown_rows_give_each_step_the_latest_warning_at_or_before_it() -> None:
    rows = [
        TrajectoryRow(round(k * 0.1, 1), k * 1.0, 10.0, 0.0, "R", 80.0, "red") for k in range(15)
    ]
    shown = shown_rows(rows, [_warning(0.5, 12.0, "yellow"), _warning(1.0, 0.0, "green")])
    assert [(r.u, r.color) for r in shown] == [
        *[(None, None)] * 5,
        *[(12.0, "yellow")] * 5,
        *[(0.0, "green")] * 5,
    ]
    kinematics = [(r.t_s, r.x_m, r.v_mps, r.a_mps2, r.signal) for r in rows]
    assert [(r.t_s, r.x_m, r.v_mps, r.a_mps2, r.signal) for r in shown] == kinematics


def test_green_at_red_reads_the_signal_over_the_step_the_warning_is_shown() -> None:
    # standing 2.4 m before the bar; the row at 5.0 s ends the red's last step, green after
    rows = constant_speed_rows(-2.4, 0.0, 61, signal=lambda t: "R" if t <= 5.0 + 1e-9 else "G")
    verdict = judge_rows(rows)

    def green_at_red_s(warnings: list[ReceivedWarning]) -> float:
        shown = shown_rows(rows, warnings)
        return compute_metrics(shown, warnings, verdict, INFO)["warning_quality"]["green_at_red_s"]

    # green all along: counted while pulling away at 2.6 m/s^2 would still reach the bar in
    # the red (1.3 t^2 >= 2.4 m: the red more than 1.36 s from its end), 0.0 .. 3.6 s
    assert green_at_red_s([_warning(0.0, 0.0, "green")]) == pytest.approx(3.7)
    # green at the instant the light turns green is not shown at the red
    assert green_at_red_s([_warning(0.0, 60.0, "red"), _warning(5.0, 0.0, "green")]) == 0.0
    # green shown 2 s before the red ends: counted over 3.0 .. 3.6 s
    assert green_at_red_s([_warning(0.0, 60.0, "red"), _warning(3.0, 0.0, "green")]) == 0.7
    # 0.1 s before the green, no way of driving reaches the bar in the red: not counted
    assert green_at_red_s([_warning(0.0, 60.0, "red"), _warning(4.9, 0.0, "green")]) == 0.0


def test_a_shadow_is_scored_on_its_own_warnings_along_the_runs_trajectory() -> None:
    from dataclasses import replace

    from hil.world.reference import EGO_LEG

    red = SignalGroupTruth(state=Phase.RED, min_end_s=60.0, max_end_s=60.0, likely_end_s=60.0)
    driven = [replace(r, u=50.0, color="red") for r in braking_rows()]  # the driving warner's
    verdict = judge_rows(driven, {EGO_LEG.signal_group: red})
    shadow = [_warning(3.0, 40.0, "red", stamp=2.5), _warning(0.0, -5.0, "green", stamp=0.0)]
    m = shadow_metrics(driven, shadow, verdict)
    assert set(m) == {
        "warning_count", "warning_max", "warning_color_changes", "first_warning_t_s",
        "first_spat_t_s", "first_warning_after_spat_s", "spat_age_ms_p50", "warning_quality",
    }  # fmt: skip
    assert (m["warning_count"], m["warning_max"], m["first_warning_t_s"]) == (2, 40.0, 3.0)
    assert m["first_warning_after_spat_s"] == 3.0 and m["warning_color_changes"] == 1
    q = m["warning_quality"]
    assert q["accel_advice_when_stop_needed_s"] == pytest.approx(3.0, abs=0.15)  # to t = 3 s
    assert q["false_green_s"] == pytest.approx(3.0, abs=0.15) and not q["missed"]
    assert q["warn_after_spat_s"] == 3.0
    own = compute_metrics(driven, [_warning(0.0, 50.0, "red")], verdict, INFO)
    assert own["warning_quality"]["accel_advice_when_stop_needed_s"] == 0.0


def _dotted(tree: dict[str, Any], prefix: str = "") -> set[str]:
    out: set[str] = set()
    for key, value in tree.items():
        name = f"{prefix}{key}"
        out |= _dotted(value, f"{name}.") if isinstance(value, dict) else {name}
    return out


def test_the_declared_metric_names_are_the_keys_compute_metrics_produces() -> None:
    from hil.scenarios.metric_names import (
        QUALITY_METRICS,
        RUN_METRICS,
        SUMMARY_METRICS,
        SURROGATE_METRICS,
        TIMING_KEYS,
        is_metric_name,
    )

    rows = braking_rows(lead=True)
    produced = _dotted(_metrics(rows, [_warning(1.0, 20.0, "red", stamp=0.5)]))
    quality = {f"warning_quality.{q}" for q in QUALITY_METRICS}
    surrogate = {f"surrogate_safety.{s}" for s in SURROGATE_METRICS}
    assert produced == {*RUN_METRICS, *SUMMARY_METRICS, *TIMING_KEYS, *quality, *surrogate}
    shadow = _dotted(shadow_metrics(rows, [], judge_rows(rows)))
    assert shadow == {*SUMMARY_METRICS, *quality}
    assert all(is_metric_name(name) for name in produced)
    assert all(is_metric_name(f"shadows.baseline.{name}") for name in shadow)
    assert not is_metric_name("shadows.baseline.red_light_violation")  # the run's, not a shadow's
