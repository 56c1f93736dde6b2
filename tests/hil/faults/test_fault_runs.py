"""Faults through the real processes: one lockstep run of `examples/faults/spat-defects.toml`
(six faults in turn, windows apart), judged from its recording and metrics.json, plus one
run with a fault the warner cannot see.

One shared run keeps the cost at one scenario: each fault's window is far enough from the
next (3 s, then 3 s clear) that what the recording shows in a window is that fault's alone.
Every kind is also checked in-process on its real encoded messages (`tests/rsu_sim/
test_rsu_faults.py`, `tests/rlrws/bus/test_link_faults.py`, `tests/obu_sim/`) and for its
detection (`tests/rlrws/app/test_fault_detection.py`).
"""

from __future__ import annotations

import json
from datetime import timedelta
from pathlib import Path
from typing import Any

import pytest
from support.lockstep_runs import run_ok, warm_run_fn
from support.recordings import air_spats, messages, within
from support.shared_runs import SharedRuns

from hil.run.fault_run import run_with_fault
from hil.scenarios import load_scenario
from hil.sim.trajectory import read_trajectory
from rlrws.app.monitor import MonitorSettings
from rlrws.j2735.timefields import moy_dsecond_to_utc

pytestmark = pytest.mark.hil
EXAMPLE = Path(__file__).parents[3] / "examples" / "faults" / "spat-defects.toml"
LATENCY_S = 0.15
SPAT_MAX_AGE_S = 0.5
PREDICT_S = 0.2
INTERSECTION = 1821
V2X_RANGE_M = 480.0  # the RSU's 500 m, less its distance from the ego's stop bar


def _run(out: Path) -> Path:
    run_ok(EXAMPLE, out)
    return out


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return _run(tmp_path_factory.mktemp("faults"))


@pytest.fixture(scope="module")
def air(run_dir: Path) -> list[dict[str, Any]]:
    return list(messages(run_dir, "/rsu-sim/v2x/air"))


def test_frozen_spat_repeats_one_message_in_its_window_only(air: list[dict[str, Any]]) -> None:
    spats = air_spats(air)
    window = {json.dumps(s, sort_keys=True) for t, s in spats if within(t, 16.0, 19.0)}
    assert len(window) == 1
    around = [
        json.dumps(s, sort_keys=True)
        for t, s in spats
        if within(t, 14.0, 16.0) or within(t, 19.0, 21.0)
    ]
    assert len(set(around)) == len(around) == 40


def test_outage_sends_nothing_in_its_window(air: list[dict[str, Any]]) -> None:
    created = [m["created_s"] for m in air]
    assert not [t for t in created if within(t, 22.0, 25.0)]
    assert [t for t in created if within(t, 21.0, 22.0)] and [
        t for t in created if within(t, 25.0, 26.0)
    ]


def test_wrong_intersection_id_in_its_window_only(air: list[dict[str, Any]]) -> None:
    for t, s in air_spats(air):
        (inter,) = s["intersections"]
        assert (inter["id"]["id"] != INTERSECTION) == within(t, 28.0, 31.0), t


def test_latency_step_in_its_window_only(air: list[dict[str, Any]]) -> None:
    for m in air:
        delay = m["deliver_at_s"] - m["created_s"]
        expected = LATENCY_S + (1.0 if within(m["created_s"], 34.0, 37.0) else 0.0)
        assert delay == pytest.approx(expected, abs=1e-6), m["created_s"]


def test_clock_offset_in_its_window_only(air: list[dict[str, Any]]) -> None:
    t0 = load_scenario(EXAMPLE).utc_t0
    for t, s in air_spats(air):
        if within(t, 16.0, 19.0):
            continue  # frozen: the stamp of 16.0
        (inter,) = s["intersections"]
        made = moy_dsecond_to_utc(inter["moy"], inter["timeStamp"], t0.year)
        assert made is not None
        ahead = (made - (t0 + timedelta(seconds=t))).total_seconds()
        assert ahead == pytest.approx(3.0 if within(t, 40.0, 43.0) else 0.0, abs=0.002), t


def test_loss_burst_loses_messages_in_its_window_only(air: list[dict[str, Any]]) -> None:
    sent = sorted(air, key=lambda m: m["seq"])  # recorded in delivery order
    gaps = [
        (a["created_s"], b["created_s"])
        for a, b in zip(sent, sent[1:], strict=False)
        if b["seq"] - a["seq"] > 1
    ]
    assert gaps and all(a >= 46.0 and b < 49.2 for a, b in gaps), gaps


def warnings_before(run_dir: Path, t_s: float) -> list[dict[str, Any]]:
    """The recorded warnings issued before `t_s`."""
    warnings = (m["message"] for m in messages(run_dir, "/rlrws-warner/warner/warning"))
    return [w for w in warnings if w["t_s"] < t_s]


def _held_s(kind: str) -> float:
    """How long after its end a fault's SPaTs are still distrusted: the RSU's clock moves
    every end it sends, so when it steps back the ends jump, and the conflict monitor
    believes the SPaT again after `stable_s` of consistent ones (rlrws.app.monitor)."""
    return MonitorSettings().stable_s if kind == "rsu-clock-offset" else 0.0


def test_the_warner_detects_and_recovers_and_is_never_coloured_while_degraded(
    run_dir: Path,
) -> None:
    metrics = json.loads((run_dir / "metrics.json").read_text())
    outcomes = {f["kind"]: f for f in metrics["faults"]}
    detected = (
        "spat-frozen",
        "rsu-outage",
        "spat-intersection-id-wrong",
        "link-latency",
        "rsu-clock-offset",
    )
    for kind in detected:
        f = outcomes[kind]
        assert f["detected"] and not f["degraded_at_start"], kind
        # at the prediction (5 Hz) after the SPaT in use is 0.5 s old or inconsistent when
        # the display shows advice (an alarm takes it back); else at the next warning
        shown = warnings_before(run_dir, f["start_s"])[-1]["status"]
        bound = LATENCY_S + SPAT_MAX_AGE_S + PREDICT_S if shown in ("ok", "fallback") else 1.0
        assert 0.0 < f["time_to_degraded_s"] <= bound, (kind, shown)
        assert 0.0 < f["recovered_after_s"] <= _held_s(kind) + 1.0 + LATENCY_S, kind
    assert outcomes["link-loss"]["detected"] is False  # 0.5 loss at 10 Hz: never 0.5 s silent
    warnings = list(messages(run_dir, "/rlrws-warner/warner/warning"))
    windows = [
        (f["start_s"], f["end_s"] + _held_s(f["kind"]) + 1.0 + LATENCY_S) for f in metrics["faults"]
    ]
    first_spat = metrics["first_spat_t_s"]
    # the ego runs the red (see the scenario) and leaves V2X range 500 m past the bar
    in_range = [r.t_s for r in read_trajectory(run_dir / "trajectory.csv") if r.x_m < V2X_RANGE_M]
    for w in (m["message"] for m in warnings):
        if w["status"] == "degraded":
            assert w["color"] == "none"
            if first_spat < w["t_s"] <= in_range[-1]:
                assert any(a <= w["t_s"] <= b for a, b in windows), w["t_s"]


def test_the_same_scenario_and_seed_give_the_same_run(run_dir: Path, tmp_path: Path) -> None:
    again = _run(tmp_path / "again")
    for name in ("metrics.json", "trajectory.csv"):
        assert (again / name).read_bytes() == (run_dir / name).read_bytes(), name


def test_an_undetectable_end_time_offset_shows_in_the_scores(tmp_path: Path) -> None:
    """The green's end time sent 4 s late on single-green-to-red while the ego approaches
    (the first 40 s; it is at the bar at about 33 s): a plausible SPaT, so the warner is not
    degraded for it while it holds (only when it ends: the ends jump back, the ego long past
    the bar), and the scores carry the consequence."""
    clean = _run_clean(tmp_path / "clean")
    outcome = run_with_fault(
        "single-green-to-red",
        "spat-end-time-offset",
        0.0,
        40.0,
        target=2,
        params={"offset_s": 4.0},
        out_dir=tmp_path / "offset",
        run_fn=warm_run_fn(),
    )
    assert outcome["degraded_at_start"] is True
    assert outcome["time_to_degraded_s"] > 40.0  # once the fault ended
    faulty = json.loads((tmp_path / "offset" / "metrics.json").read_text())
    changed = {
        k for k in ("red_light_violation", "peak_decel_mps2", "stop_gap_m") if faulty[k] != clean[k]
    } | {
        f"warning_quality.{k}"
        for k, v in faulty["warning_quality"].items()
        if v != clean["warning_quality"][k]
    }
    assert changed, "the wrong end time changed nothing"


def _run_clean(out: Path) -> dict[str, Any]:
    run_ok("single-green-to-red", out)
    return json.loads((out / "metrics.json").read_text())


ROLLOVER = Path(__file__).parents[3] / "examples" / "faults" / "timemark-rollover.toml"


def test_a_run_across_the_top_of_the_hour_is_single_reds_and_the_rollover_fault_is_not(
    tmp_path: Path, shared_runs: SharedRuns
) -> None:
    """single-red moved to end its red 25 s past the top of the UTC hour drives exactly as
    single-red: TimeMarks wrap. With `timemark-rollover` (end times past the hour saturated
    at 35999 before the hour turns) the red's end jumps 25 s earlier when the saturation
    starts: the conflict monitor degrades the warning for `stable_s`, after which the steady,
    plausible SPaT is believed and shows green into the red; after the hour has turned the
    TimeMarks are right again."""
    faulty_sc = load_scenario(ROLLOVER)
    clean_sc = faulty_sc.model_copy(update={"faults": []})
    runs = {"single": shared_runs.run_ok("single-red").out_dir}
    for name, sc in (("hour", clean_sc), ("fault", faulty_sc)):
        out = tmp_path / name
        run_ok(sc, out)
        runs[name] = out
    trajectory = (runs["single"] / "trajectory.csv").read_bytes()
    assert (runs["hour"] / "trajectory.csv").read_bytes() == trajectory
    assert (runs["fault"] / "trajectory.csv").read_bytes() != trajectory
    for t, s in air_spats(list(messages(runs["fault"], "/rsu-sim/v2x/air"))):
        (inter,) = s["intersections"]
        group2 = next(m for m in inter["states"] if m["signalGroup"] == 2)
        saturated = group2["state-time-speed"][0]["timing"]["minEndTime"] == 35999
        assert saturated == within(t, 20.0, 30.0), t  # the red ends at 55 s: past the hour
    metrics = json.loads((runs["fault"] / "metrics.json").read_text())
    (outcome,) = metrics["faults"]
    assert outcome["detected"] is True and outcome["time_to_degraded_s"] <= 0.2 + LATENCY_S
    clean = json.loads((runs["hour"] / "metrics.json").read_text())
    assert clean["warning_quality"]["false_green_s"] == 0.0
    assert outcome["false_green_s"] > 0.0
