"""Each fault's outcome from the warnings the rig received (no process: synthetic runs)."""

from __future__ import annotations

from support.judged_rows import braking_rows, judge_rows
from support.received import received

from hil.judge.fault_outcomes import fault_outcomes
from hil.judge.metrics import shown_rows
from hil.run.fault_run import parse_param
from hil.scenarios.metric_names import FAULT_OUTCOME_METRICS
from hil.sim.warning import ReceivedWarning
from rlrws.messages.faults import FaultSpec


def _w(t: float, status: str) -> ReceivedWarning:
    color = "none" if status == "degraded" else "yellow"
    return received(t, 0.0 if status == "degraded" else 30.0, color, status, None, 1.0)


def _outcome(statuses: dict[float, str], spec: FaultSpec) -> dict[str, object]:
    rows = braking_rows()
    warnings = [_w(t, statuses.get(t, "ok")) for t in range(15)]
    (out,) = fault_outcomes([spec], rows, warnings, judge_rows(rows))
    return out


def test_detection_time_and_recovery_are_measured_from_the_window() -> None:
    spec = FaultSpec(kind="rsu-outage", start_s=4.0, duration_s=3.0)
    out = _outcome({5.0: "degraded", 6.0: "degraded", 7.0: "degraded"}, spec)
    assert out["detected"] is True and out["degraded_at_start"] is False
    assert (out["time_to_degraded_s"], out["recovered_after_s"]) == (1.0, 1.0)
    assert (out["start_s"], out["end_s"]) == (4.0, 7.0)


def test_an_outcome_holds_exactly_the_keys_a_plan_may_name() -> None:
    out = _outcome({5.0: "degraded"}, FaultSpec(kind="rsu-outage", start_s=4.0, duration_s=3.0))
    assert tuple(out) == FAULT_OUTCOME_METRICS


def test_a_green_at_red_counts_in_the_window_it_falls_in() -> None:
    """braking_rows stands 5 m before the bar on red from t = 11 s; green shown from 12 s."""
    warnings = [_w(t, "ok") for t in range(12)]
    warnings += [received(t, 0.0, "green", "ok", None, 1.0) for t in (12.0, 13.0, 14.0)]
    rows = shown_rows(braking_rows(), warnings)
    before = FaultSpec(kind="rsu-outage", start_s=4.0, duration_s=6.0)  # to 12 s with recovery
    over = FaultSpec(kind="rsu-outage", start_s=10.0, duration_s=1.0)  # to 13 s
    out = fault_outcomes([before, over], rows, warnings, judge_rows(rows))
    assert [o["green_at_red_s"] for o in out] == [0.0, 1.0]
    assert [o["false_green_s"] for o in out] == [0.0, 0.0]  # standing: under 2 m/s


def test_degraded_warnings_far_after_the_window_are_not_its_detection() -> None:
    spec = FaultSpec(kind="spat-end-time-offset", start_s=2.0, duration_s=2.0)
    out = _outcome({9.0: "degraded"}, spec)
    assert out["detected"] is False and out["time_to_degraded_s"] is None


def test_the_warners_start_up_is_not_a_detection() -> None:
    """Degraded before its first good warning (no inputs yet): a fault from t = 0 is only
    detected by a degraded warning after that, and says it started degraded."""
    spec = FaultSpec(kind="spat-end-time-offset", start_s=0.0)
    out = _outcome({0.0: "degraded", 1.0: "degraded"}, spec)
    assert out["detected"] is False and out["degraded_at_start"] is True
    assert out["end_s"] is None and out["recovered_after_s"] is None


def test_cli_params_are_json_or_text() -> None:
    assert parse_param("offset_s=4") == ("offset_s", 4)
    assert parse_param('fields=["min_end"]') == ("fields", ["min_end"])
    assert parse_param("state=permissive-Movement-Allowed") == (
        "state",
        "permissive-Movement-Allowed",
    )
