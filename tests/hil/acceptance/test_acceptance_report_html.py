"""The acceptance report.html a board reads (`hil.acceptance.report.render_html`), from a
report body as `run_plan` makes one: each criterion with its figures and units, a scenario's
own checks under the criterion that sums them up, a crashed device under test as an ERROR with
its log, the environment as a short table with the full JSON beside it."""

from __future__ import annotations

import json
import re
from pathlib import Path
from typing import Any

import pytest
from support.report_browser import assert_verdicts_coloured, opened

from hil.acceptance.plan import load_plan
from hil.acceptance.report import ENVIRONMENT_JSON, REPORT_HTML, render_html, write_report

ENVIRONMENT = {
    "code": {"describe": "v1.2-3-gabc", "commit": "abc123", "dirty": False},
    "warner": {"name": "rlrws", "config_sha256": "f" * 64, "configs": {"single-red": {"a": 1}}},
    "python": "3.11.2",
    "packages": {"numpy": "1.26.4", "rlrws-hil": "0.1.0"},
    "machine": {
        "system": "Linux",
        "release": "6.1",
        "machine": "x86_64",
        "node": "rig",
        "cpus": 2,
    },  # fmt: skip
    "date_utc": "2026-12-24T17:00:00+00:00",
    "plan_sha256": "e" * 64,
}
SCENARIO_CHECKS = [
    {"name": "no red light violation", "metric": "red_light_violation", "op": "==",
     "limit": False, "value": False, "passed": True},
    {"name": "gentle stop", "metric": "peak_decel_mps2", "op": "<=", "limit": 3.5,
     "value": 2.25, "passed": True},
]  # fmt: skip


def _evidence(folder: Path, **kw: Any) -> dict[str, Any]:
    return {"kind": "run", "name": folder.name, "mode": "lockstep", "folder": str(folder),
            "ran": True, "error": None, "checks": [], "passed": True, **kw}  # fmt: skip


def _check(name: str, metric: str, op: str, limit: Any, value: Any) -> dict[str, Any]:
    passed = {"==": value == limit, "<=": value <= limit}[op]
    return {"name": name, "metric": metric, "op": op, "limit": limit, "value": value,
            "passed": passed}  # fmt: skip


def _body(requirements: list[dict[str, Any]]) -> dict[str, Any]:
    return {
        "plan": {"name": "p", "description": "d"},
        "environment": ENVIRONMENT,
        "passed": all(r["passed"] for r in requirements),
        "requirements": requirements,
    }


def _requirement(rid: str, evidence: list[dict[str, Any]]) -> dict[str, Any]:
    passed = all(ev["passed"] for ev in evidence)
    return {"id": rid, "text": f"{rid} text", "rationale": "r", "passed": passed,
            "evidence": evidence}  # fmt: skip


def _cells(page: str, row_start: str) -> list[str]:
    """The cells' text of the table row that starts at `row_start`."""
    row = page[page.index(row_start) :].split("</tr>", 1)[0]
    return [re.sub(r"<[^>]+>", "", c) for c in re.findall(r"<td[^>]*>(.*?)</td>", row)]


def test_each_criterion_and_the_scenarios_own_checks_show_their_figures_with_units(
    tmp_path: Path,
) -> None:
    run = tmp_path / "evidence" / "runs" / "single-red-lockstep"
    run.mkdir(parents=True)
    (run / "metrics.json").write_text(json.dumps({"acceptance": {"checks": SCENARIO_CHECKS}}))
    (run / "figure.png").write_bytes(b"png")
    checks = [
        _check("the scenario's checks pass", "acceptance.passed", "==", True, True),
        _check("gentle", "peak_decel_mps2", "<=", 2.0, 2.25),
    ]
    body = _body([_requirement("R-1", [_evidence(run, checks=checks, passed=False)])])
    page = render_html(tmp_path, body)
    assert _cells(page, "<td class=\"sub\">gentle stop") == [
        "gentle stop", "peak decel (m/s²)", "2.25 m/s²", "&lt;= 3.50 m/s²", "PASS"
    ]  # fmt: skip
    assert "no red light violation" in page  # the scenario's other check, listed too
    gentle = _cells(page, "<td>gentle</td>")
    assert gentle == ["gentle", "peak decel (m/s²)", "2.25 m/s²", "&lt;= 2.00 m/s²", "FAIL"]
    assert '<td class="verdict fail">FAIL</td>' in page
    assert '<img class="thumb" src="evidence/runs/single-red-lockstep/figure.png"' in page
    assert "True == True" not in page


def test_a_crashed_device_under_test_is_an_error_with_its_logs_tail_and_a_link(
    tmp_path: Path,
) -> None:
    run = tmp_path / "evidence" / "runs" / "single-red-lockstep"
    (run / "logs").mkdir(parents=True)
    log = "\n".join(f"line {k}" for k in range(100)) + "\nTraceback: the warner fell over\n"
    (run / "logs" / "rlrws-warner.log").write_text(log)
    (run / "logs" / "hub.log").write_text("hub ok\n")
    error = f"ProcessDied: rlrws-warner exited with code 1; end of {run}/logs/rlrws-warner.log:\n"
    crashed = _evidence(run, ran=False, error=error, passed=False)
    page = render_html(tmp_path, _body([_requirement("ECO-SAFE", [crashed])]))
    assert "<h2 id='ECO-SAFE'>ECO-SAFE: <span class=\"verdict error\">ERROR</span></h2>" in page
    assert '<td class="verdict error">ERROR</td>' in page
    assert '<a href="evidence/runs/single-red-lockstep/logs/rlrws-warner.log">' in page
    assert '<a href="evidence/runs/single-red-lockstep/logs/hub.log">hub.log</a>' in page
    tail = re.search(r'<pre class="log">(.*?)</pre>', page, re.S)
    assert tail is not None and tail.group(1).endswith("Traceback: the warner fell over")
    assert "line 69" not in tail.group(1) and "line 99" in tail.group(1)
    assert "ProcessDied: rlrws-warner exited with code 1" in page


def test_a_check_that_failed_beside_a_crash_makes_the_requirement_fail(tmp_path: Path) -> None:
    ran = _evidence(tmp_path / "a", checks=[_check("g", "peak_decel_mps2", "<=", 2.0, 3.0)],
                    passed=False)  # fmt: skip
    crashed = _evidence(tmp_path / "b", ran=False, error="DutSilent: nothing for 2 s", passed=False)
    page = render_html(tmp_path, _body([_requirement("R", [ran, crashed])]))
    assert "<h2 id='R'>R: <span class=\"verdict fail\">FAIL</span></h2>" in page
    assert "left no log of the device under test" in page and "DutSilent" in page


def test_the_environment_is_a_short_table_and_its_json_is_beside_the_report(
    tmp_path: Path,
) -> None:
    write_report(tmp_path, _body([_requirement("R", [_evidence(tmp_path / "a")])]))
    page = (tmp_path / REPORT_HTML).read_text(encoding="utf-8")
    assert json.loads((tmp_path / ENVIRONMENT_JSON).read_text()) == ENVIRONMENT
    assert f'<a href="{ENVIRONMENT_JSON}">' in page
    assert "<tr><th>code</th><td>v1.2-3-gabc (abc123)</td></tr>" in page
    assert "<tr><th>machine</th><td>rig: Linux 6.1 x86_64, 2 CPUs</td></tr>" in page
    assert '"configs"' not in page and "<pre>" not in page  # no JSON dump
    assert f"  {ENVIRONMENT_JSON}" in (tmp_path / "manifest.sha256").read_text()


@pytest.mark.processes
def test_the_report_opens_in_a_browser_with_coloured_verdicts(tmp_path: Path) -> None:
    good = _evidence(tmp_path / "a", checks=[_check("g", "peak_decel_mps2", "<=", 2.0, 1.0)])
    bad = _evidence(
        tmp_path / "b", checks=[_check("g", "peak_decel_mps2", "<=", 2.0, 3.0)], passed=False
    )
    crashed = _evidence(tmp_path / "c", ran=False, error="DutSilent: nothing", passed=False)
    requirements = [_requirement("OK", [good]), _requirement("BAD", [bad]),
                    _requirement("CRASH", [crashed])]  # fmt: skip
    write_report(tmp_path, _body(requirements))
    with opened(tmp_path / REPORT_HTML) as (page, errors):
        assert_verdicts_coloured(page, {"PASS", "FAIL", "ERROR"})
        assert errors == []


def test_the_logs_end_is_shown_once_when_the_error_quotes_it(tmp_path: Path) -> None:
    run = tmp_path / "run"
    (run / "logs").mkdir(parents=True)
    (run / "logs" / "rlrws-warner.log").write_text("warner starting\nfatal: no calibration\n")
    error = "ProcessDied: rlrws-warner exited with code 3; end of x:\n"
    error += "warner starting\nfatal: no calibration"
    crashed = _evidence(run, ran=False, error=error, passed=False)
    page = render_html(tmp_path, _body([_requirement("R", [crashed])]))
    assert page.count("fatal: no calibration") == 1


def test_the_screenshots_plan_loads() -> None:
    """tools/report_screenshot_plan.toml, the plan of the acceptance report's screenshots."""
    plan, _ = load_plan(str(Path(__file__).parents[3] / "tools" / "report_screenshot_plan.toml"))
    assert [r.id for r in plan.requirements] == ["SHOT-CHECKS", "SHOT-GENTLE"]


def test_a_run_whose_player_does_not_read_says_why(tmp_path: Path) -> None:
    run = tmp_path / "run"
    run.mkdir()
    (run / "player.json").write_text("{not json")
    page = render_html(tmp_path, _body([_requirement("R", [_evidence(run)])]))
    assert "<p>run (lockstep): what the driver saw: no player: " in page
