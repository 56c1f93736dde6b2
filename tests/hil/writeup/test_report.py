"""Suite aggregation and the report, driven through a fake rig `run_fn`.

The fake writes what the rig writes (trajectory.csv, metrics.json from compute_metrics) for
hand-made kinematics, so the figures, the cross-run targets, report.md and the JUnit XML
are exercised on real files; the closed loop itself is tested with the rig.
"""

from __future__ import annotations

import io
import json
import re
import xml.etree.ElementTree as ET
from collections.abc import Mapping
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import pytest
from rich.console import Console
from support.received import received
from support.report_browser import assert_verdicts_coloured, opened

from hil.judge.metrics import (
    RunInfo,
    compute_metrics,
    evaluate_acceptance,
    shadow_metrics,
    write_json,
)
from hil.judge.oracle import OracleResult, Violation
from hil.scenarios.model import Check
from hil.sim.trajectory import TrajectoryRow, write_trajectory
from hil.sim.warning import ReceivedWarning
from hil.suite.matrix import (
    run_matrix,
)
from hil.suite.targets import ReproductionSettings, evaluate_targets
from hil.writeup.junit import junit_xml
from hil.writeup.player import read_player, write_player
from hil.writeup.suite_report import (
    SuiteResult,
    finish_suite,
    junit_suites,
    render_markdown,
)
from rlrws.common.types import Phase

NAMES = ("single-red", "single-green-to-red", "platoon-green-to-red", "single-ignore")
CHECKS = [
    Check(name="no violation", metric="red_light_violation", op="==", limit=False),
]


@dataclass(frozen=True)
class Scenario:
    name: str


def _verdict(rows: list[TrajectoryRow], run_red: bool) -> OracleResult:
    """What the oracle says of the fake's kinematics (the fake knows what it drove)."""
    stop = next((r for r in rows if r.v_mps < 0.1), None)
    gaps = [r.gap_m() for r in rows if r.gap_m() is not None]
    return OracleResult(
        violation=Violation(5.0, 20.0, Phase.RED) if run_red else None,
        collisions=(),
        stopped_before_bar=stop is not None,
        stop_gap_m=-stop.x_m if stop else None,
        stop_t_s=stop.t_s if stop else None,
        crossed_bar_s=5.0 if run_red else None,
        crossing_signal=Phase.RED if run_red else None,
        crossing_speed_mps=20.0 if run_red else None,
        peak_decel_mps2=max(-r.a_mps2 for r in rows),
        min_time_headway_s=min(gaps) / 20.0 if gaps else None,  # type: ignore[type-var]
        min_gap_m=min(gaps) if gaps else None,  # type: ignore[type-var]
        steps=len(rows),
    )


@dataclass(frozen=True)
class Result:
    ok: bool
    error: str | None
    metrics: dict[str, Any]
    out_dir: Path


def _rows(decel: float, lead: bool, run_red: bool) -> list[TrajectoryRow]:
    """20 m/s from -250 m; brakes at `decel` to a stop (or keeps going when run_red); the
    light is green to 3 s, yellow to 5 s, then red."""
    rows, x, v = [], -250.0, 20.0
    brake_x = -250.0 if run_red else -(20.0**2) / (2 * decel) - 2.0
    for k in range(300):
        a = -decel if (x >= brake_x and v > 0 and not run_red) else 0.0
        if k:
            v = max(0.0, v + a * 0.1)
            x += v * 0.1
        lead_x = x + 40.0 if lead else None
        rows.append(
            TrajectoryRow(
                k / 10,
                x,
                v,
                a,
                "G" if k < 30 else "Y" if k < 50 else "R",
                u=None,
                lead_x_m=lead_x,
                lead_v_mps=v if lead else None,
            )
        )
    return rows


def _shown(row: TrajectoryRow, warnings: list[ReceivedWarning]) -> TrajectoryRow:
    """The row with the latest warning received by its time, as the rig records it."""
    latest = [w for w in warnings if w.t_s <= row.t_s]
    if not latest:
        return row
    return replace(row, u=latest[-1].value, color=latest[-1].color)


def _warnings(scenario: str, warner: str, delay_s: float = 0.0) -> list[ReceivedWarning]:
    """A warner's decisions in the fake runs; a shadow baseline warns `delay_s` later than
    in its own loop."""
    if warner == "none":
        return []
    if warner == "baseline":
        t_warn = (6.0 if scenario.startswith("platoon") else 2.0) + delay_s
        return [
            received(float(t), 100.0 if t >= t_warn else 0.0,
                          "red" if t >= t_warn else "green", "ok", t - 0.05, 1.0)
            for t in range(2, 10)
        ]  # fmt: skip
    return [received(float(t), 10.0 * t, "yellow", "ok", t - 0.05, 20.0) for t in range(2, 10)]


class FakeRig:
    """Stands in for hil.run.rig.run_scenario with known outcomes per scenario and warner."""

    def __init__(self, proposed_decel: float = 1.2, fail: str | None = None) -> None:
        self.proposed_decel = proposed_decel
        self.fail = fail
        self.calls: list[tuple[str, str, str | None, str, int | None]] = []
        self.shadows: dict[tuple[str, str, str | None], list[tuple[str, ...]]] = {}

    def __call__(
        self, scenario: Scenario, *, warner: str, driver: str | None, mode: str,
        seed: int | None, out_dir: Path, shadows: tuple[str, ...],
        warner_settings: Mapping[str, Any],
    ) -> Result:  # fmt: skip
        self.calls.append((scenario.name, warner, driver, mode, seed))
        self.shadows.setdefault((scenario.name, warner, driver), []).append(shadows)
        if (scenario.name, warner) == self.fail:
            raise RuntimeError("rlrws-warner exited with code 1: boom")
        decel = {"rlrws": self.proposed_decel, "baseline": 3.0, "none": 4.5}[warner]
        run_red = driver == "red-runner"
        rows = _rows(decel, lead=scenario.name.startswith("platoon"), run_red=run_red)
        warnings = _warnings(scenario.name, warner)
        rows = [_shown(r, warnings) for r in rows]
        driver_name = driver or (
            "ignore-until" if scenario.name == "single-ignore" else "compliant"
        )
        info = RunInfo(scenario.name, warner, driver_name, "lockstep", seed)  # type: ignore[arg-type]
        verdict = _verdict(rows, run_red)
        metrics = compute_metrics(rows, warnings, verdict, info)
        if shadows:
            metrics["shadows"] = {
                name: shadow_metrics(rows, _warnings(scenario.name, name, delay_s=1.0), verdict)
                for name in shadows
            }
        metrics["acceptance"] = evaluate_acceptance(metrics, [] if run_red else CHECKS)
        write_trajectory(out_dir / "trajectory.csv", rows)
        write_json(out_dir / "metrics.json", metrics)
        write_player(out_dir, warnings, rows)
        return Result(True, None, metrics, out_dir)


def _console() -> tuple[Console, io.StringIO]:
    buf = io.StringIO()
    return Console(file=buf, width=200, force_terminal=False), buf


def _suite(tmp_path: Path, rig: FakeRig, junit: bool = True) -> tuple[SuiteResult, str]:
    console, buf = _console()
    out = tmp_path / "suite"
    outcomes = run_matrix([Scenario(n) for n in NAMES], rig, out, seed=3, console=console)
    junit_path = tmp_path / "junit.xml" if junit else None
    result = finish_suite(outcomes, out, junit_path=junit_path, console=console)
    return result, buf.getvalue()


def test_suite_passes_and_computes_cross_run_targets(tmp_path: Path) -> None:
    rig = FakeRig()
    result, text = _suite(tmp_path, rig)
    assert len(rig.calls) == 17  # 4 scenarios x 4 variants, and the red runner
    assert ("single-red", "none", "sumo-default", "lockstep", 3) in rig.calls
    assert ("single-red", "rlrws", None, "lockstep", 3) in rig.calls
    targets = {t.name: t for t in result.targets}
    reduction = targets["single-red: peak decel reduction vs sumo-default"]
    assert reduction.passed and reduction.value == f"{1 - 1.2 / 4.5:.1%}"
    assert targets["single-red/red-runner: the violation is detected"].passed
    assert targets["platoon-green-to-red: proposed warns earlier than the baseline"].passed
    assert targets["single-green-to-red: baseline warns as soon as SPaT is received"].passed
    assert targets["platoon-green-to-red: compliant driver safe"].passed
    assert "single-ignore: compliant driver safe" not in targets
    assert all(t.passed for t in result.targets), [t for t in result.targets if not t.passed]
    assert result.passed
    out = tmp_path / "suite"
    for name in NAMES:
        assert (out / name / "figure.png").stat().st_size > 10_000
    report = (out / "report.md").read_text()
    assert "**PASS**" in report and "![single-red](single-red/figure.png)" in report
    # the proposed warner's runs carry the baseline as a shadow (its paper formulation's
    # runs do not), no other run has one
    assert rig.shadows[("single-red", "rlrws", None)] == [("baseline",), ()]
    assert rig.shadows[("single-red", "baseline", None)] == [()]
    both_ways = report[report.index("## The baseline both ways") :].split("\n\n")
    assert "brakes at a fixed 3 m/s²" in both_ways[1].replace("\n", " ")
    table = both_ways[2].splitlines()
    assert len(table) == 2 + len(NAMES)
    # own loop 6 s, as a shadow 7 s (it warns a second later there), proposed 2 s
    assert (
        "| platoon-green-to-red | 6.00 | 3.00 | 7.00 | 2.00 |"
        in table[2 + NAMES.index("platoon-green-to-red")]
    )
    assert table[0].endswith("| as a shadow: nuisance s | as a shadow: green at red s |")
    quality = report[report.index("## Warning quality") :].split("\n\n")[2].splitlines()
    assert "| false green s | green at red s | flip-flops |" in quality[0]
    # the lead keeps the ego's speed (no TTC); the yellow comes 192 m out at 20 m/s, where a
    # comfortable stop (86.7 m) is possible: in no dilemma zone
    surrogate = report[report.index("## Surrogate safety") :].split("\n\n")[2].splitlines()
    assert surrogate[0].endswith(
        "| min TTC s | max DRAC m/s² | TTC < 1.5 s for s | in dilemma zone at yellow |"
    )
    assert (
        "| platoon-green-to-red | proposed | rlrws | compliant | PASS | – | – | – | no |"
        in surrogate
    )
    summary = json.loads((out / "suite.json").read_text())
    assert summary["passed"] is True and len(summary["runs"]) == 17
    assert "suite PASS" in text and "reproduction targets" in text


def test_the_suite_page_plays_each_run_that_showed_warnings(tmp_path: Path) -> None:
    rig = FakeRig()
    result, _ = _suite(tmp_path, rig, junit=False)
    page = (tmp_path / "suite" / "report.html").read_text(encoding="utf-8")
    assert 'RLRWS HIL suite: <span class="pass">PASS</span>' in page
    played = [o for o in result.outcomes if o.spec.variant.warner != "none"]
    keys = re.findall(r'<section class="player" id="player-[^"]+" data-player="([^"]+)"', page)
    assert keys == [f"{o.spec.scenario}-{o.spec.variant.name}" for o in played]
    assert len(keys) == 13  # 17 runs, of which the 4 SUMO-default ones warn nothing
    embedded = re.findall(
        r'<script type="application/json" class="player-data">(.*?)</script>', page
    )
    assert [json.loads(text) for text in embedded] == [read_player(o.spec.out_dir) for o in played]
    assert page.count("RlrwsPlayer = {") == 1  # the scripts once, whatever the players


def test_too_hard_braking_fails_the_targets(tmp_path: Path) -> None:
    result, text = _suite(tmp_path, FakeRig(proposed_decel=2.0), junit=False)
    failed = {t.name for t in result.targets if not t.passed}
    assert failed == {
        "single-red: peak decel",
        "single-red: peak decel reduction vs sumo-default",
    }
    assert not result.passed and "suite FAIL" in text


def test_a_failed_run_is_reported_and_the_suite_goes_on(tmp_path: Path) -> None:
    rig = FakeRig(fail=("single-red", "none"))
    result, text = _suite(tmp_path, rig)
    assert len(rig.calls) == 17  # the rest still ran
    bad = [o for o in result.outcomes if not o.ok]
    assert len(bad) == 1 and "RuntimeError: rlrws-warner exited with code 1: boom" in bad[0].error
    target = {t.name: t for t in result.targets}["single-red: peak decel reduction vs sumo-default"]
    assert not target.passed and "single-red/sumo-default" in target.detail
    assert "boom" in text and not result.passed
    root = ET.parse(tmp_path / "junit.xml").getroot()
    assert root.get("tests") == str(17 + len(result.targets))
    runs = root.find("testsuite[@name='runs']")
    assert runs is not None and (runs.get("failures"), runs.get("errors")) == ("0", "1")
    case = "testcase[@classname='runs.single-red'][@name='single-red / sumo-default']"
    error = runs.find(f"{case}/error")  # it could not be judged: an error, not a failure
    assert error is not None and "boom" in error.get("message", "")
    assert "## Failures" in (tmp_path / "suite" / "report.md").read_text()


def test_empty_suite_targets_all_fail_and_render(tmp_path: Path) -> None:
    targets = evaluate_targets([], ReproductionSettings())
    assert targets and not any(t.passed for t in targets)
    text = render_markdown([], targets, {}, tmp_path)
    assert "**FAIL**" in text and "0 of" in text
    root = junit_xml("suite", junit_suites([], targets))
    assert root.failures == len(targets)


def test_finish_run_writes_each_shadows_decisions_and_metrics(tmp_path: Path) -> None:
    from hil.writeup.run_report import finish_run

    rows = _rows(1.2, lead=False, run_red=False)
    warnings = [received(float(t), 20.0, "yellow", "ok", t - 0.1, 5.0) for t in range(9)]
    shadow = [received(float(t), 100.0, "red", "ok", t - 0.1, 1.0) for t in range(3, 9)]
    info = RunInfo("single-red", "rlrws", "compliant", "lockstep", 1)
    verdict = _verdict(rows, False)
    metrics = finish_run(tmp_path, rows, warnings, verdict, info, CHECKS, shadows={"b": shadow})
    assert metrics["shadows"]["b"] == shadow_metrics(rows, shadow, verdict)
    assert metrics["shadows"]["b"]["first_warning_t_s"] == 3.0
    assert metrics["first_warning_t_s"] == 0.0  # the run's own warner's
    lines = (tmp_path / "shadow" / "b" / "warnings.csv").read_text().splitlines()
    assert lines[0] == "t_s,u,color,status,need" and len(lines) == 7
    assert lines[1].startswith("3.000,100.000,red,ok,")
    on_disk = json.loads((tmp_path / "metrics.json").read_text())
    assert on_disk["shadows"]["b"]["warning_count"] == 6


def test_finish_run_writes_deterministic_metrics_timing_and_figure(tmp_path: Path) -> None:
    from hil.writeup.run_report import finish_run

    def once(out: Path, solve_ms: float) -> bytes:
        rows = _rows(1.2, lead=True, run_red=False)
        warnings = [received(float(t), 20.0, "yellow", "ok", t - 0.1, solve_ms) for t in range(9)]
        info = RunInfo("single-red", "rlrws", "compliant", "lockstep", 1)
        write_trajectory(out / "trajectory.csv", rows)
        metrics = finish_run(out, rows, warnings, _verdict(rows, False), info, CHECKS)
        assert metrics["acceptance"]["passed"] is True
        assert (out / "figure.png").is_file()
        return (out / "trajectory.csv").read_bytes() + (out / "metrics.json").read_bytes()

    # compute times differ between the two runs: only timing.json may differ
    assert once(tmp_path / "a", solve_ms=12.0) == once(tmp_path / "b", solve_ms=31.0)
    timing_a = json.loads((tmp_path / "a" / "timing.json").read_text())
    timing_b = json.loads((tmp_path / "b" / "timing.json").read_text())
    assert (timing_a["cycle_ms_p50"], timing_b["cycle_ms_p50"]) == (12.0, 31.0)


@pytest.mark.processes
def test_the_suite_page_opens_in_a_browser_with_coloured_verdicts(tmp_path: Path) -> None:
    _suite(tmp_path, FakeRig(proposed_decel=2.0), junit=False)  # some targets fail
    with opened(tmp_path / "suite" / "report.html") as (page, errors):
        assert_verdicts_coloured(page, {"PASS", "FAIL"})
        assert errors == []


def test_the_suite_page_shows_each_scenarios_figure_from_beside_it(tmp_path: Path) -> None:
    result, _ = _suite(tmp_path, FakeRig(), junit=False)
    page = (tmp_path / "suite" / "report.html").read_text(encoding="utf-8")
    srcs = re.findall(r'<img class="thumb" src="([^"]+)"', page)
    assert srcs and srcs == [f"{name}/figure.png" for name in result.figures]
    assert all((tmp_path / "suite" / src).is_file() for src in srcs)
