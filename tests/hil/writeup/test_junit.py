"""The suite's, acceptance's and campaigns' JUnit files (`hil.writeup.junit`): each valid
JUnit XML (tests/hil/writeup/junit.xsd), a case per run named for what a person knows it by
(no hash), with its time, seed and re-run command, a failure naming the failed checks with
their figures, and an error with the log's tail for a device under test that crashed or fell
silent, from fake rigs that leave what the rig leaves (no real runs)."""

from __future__ import annotations

import json
import re
import shlex
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Any

import pytest
import xmlschema

from hil.acceptance.runs import run_plan
from hil.campaign.design import plan_design
from hil.campaign.junit_cases import NOT_RUN, write_campaign_junit
from hil.campaign.model import load_campaign
from hil.campaign.points import load_bases, plan_points
from hil.campaign.runner import base_row, run_dir_of
from hil.run.rig import RunResult
from hil.scenarios.loader import load_scenario
from hil.suite.matrix import BASELINE, PROPOSED, SUMO_DEFAULT, RunOutcome, RunSpec
from hil.suite.targets import TargetResult
from hil.writeup.junit import LOGS_DIR
from hil.writeup.suite_report import write_junit

SCHEMA = xmlschema.XMLSchema(Path(__file__).with_name("junit.xsd"))
HASH = re.compile(r"[0-9a-f]{12,}")
DUT_LOG = ["qp solver ready", "decoding SPaT", "Traceback (most recent call last):", "boom"]
SILENT = "DutSilent: rlrws-warner: a grant not acked for 5.0 s (the DUT is silent)"
CHECK = {"name": "no violation", "metric": "red_light_violation", "op": "==", "limit": False}


def _dut_log(folder: Path) -> Path:
    """What the rig leaves of a device under test in its run folder: its log."""
    log = folder / LOGS_DIR / "rlrws-warner.log"
    log.parent.mkdir(parents=True, exist_ok=True)
    log.write_text("\n".join(DUT_LOG) + "\n")
    return log


def _crashed(folder: Path) -> str:
    """The rig's reason for a device under test that exited (`ManagedProcess.died`): its code
    and the end of its log, quoted."""
    log = _dut_log(folder)
    return f"ProcessDied: rlrws-warner exited with code 1; end of {log}:\n" + "\n".join(DUT_LOG)


def _cases(path: Path) -> list[ET.Element]:
    SCHEMA.validate(str(path))  # raises naming what is not JUnit XML
    cases = ET.parse(path).getroot().findall(".//testcase")
    assert cases
    for case in cases:
        for text in (case.get("name", ""), case.get("classname", "")):
            assert not HASH.search(text), text
    return cases


def _props(case: ET.Element) -> dict[str, str]:
    return {p.get("name", ""): p.get("value", "") for p in case.findall("properties/property")}


def _by_name(cases: list[ET.Element]) -> dict[str, ET.Element]:
    return {c.get("name", ""): c for c in cases}


def test_the_suites_junit_file(tmp_path: Path) -> None:
    def spec(variant: Any) -> RunSpec:
        return RunSpec("single-red", variant, "lockstep", 4, tmp_path / variant.name)

    metrics = {"driver": "compliant", "red_light_violation": True}
    checks = {"passed": False, "checks": [{**CHECK, "value": True, "passed": False}]}
    crashed = spec(BASELINE)
    outcomes = [
        RunOutcome(spec(PROPOSED), True, None, {**metrics, "acceptance": checks}, 70.25),
        RunOutcome(crashed, False, _crashed(crashed.out_dir), None, 3.5),
        RunOutcome(spec(SUMO_DEFAULT), True, None, metrics, 12.0),
    ]
    targets = [TargetResult("single-red: peak decel", False, "3.10 m/s²", "<= 3.0", "too hard")]
    cases = _by_name(_cases(write_junit(tmp_path / "junit.xml", outcomes, targets)))
    proposed = cases["single-red / proposed"]
    assert proposed.get("time") == "70.25" and cases["single-red / baseline"].get("time") == "3.5"
    failure = proposed.find("failure")
    assert failure is not None and "no violation (True == False)" in failure.get("message", "")
    assert "red_light_violation = True (limit == False)" in (failure.text or "")
    assert _props(proposed) == {
        "seed": "4",
        "repro": "rlrws-hil run single-red --warner rlrws --seed 4 --mode lockstep "
        "--shadow baseline",
        "warner": "rlrws",
        "driver": "compliant",
        "mode": "lockstep",
        "folder": str(tmp_path / "proposed"),
    }
    error = cases["single-red / baseline"].find("error")
    assert error is not None and "rlrws-warner exited with code 1" in error.get("message", "")
    assert (error.text or "").count("Traceback") == 1  # the rig's reason quotes the log already
    default = cases["single-red / sumo-default"]  # not gating: it passes once it ran
    assert default.find("failure") is None and default.find("error") is None
    assert cases["single-red: peak decel"].find("failure") is not None


class CrashingRig:
    """The rig's run function with fixed metrics, whose device under test crashes in one
    scenario and is silent in another, leaving its log as the rig does."""

    def __call__(self, scenario: Any, *, mode: str, out_dir: Path, **_kw: Any) -> RunResult:
        out_dir.mkdir(parents=True, exist_ok=True)
        if scenario.name == "single-green-go":
            return RunResult(False, out_dir, error=_crashed(out_dir), wall_s=2.0)
        if scenario.name == "single-dilemma":
            _dut_log(out_dir)
            return RunResult(False, out_dir, error=SILENT, wall_s=6.0)
        metrics = {"collision": False, "peak_decel_mps2": 3.5}
        (out_dir / "metrics.json").write_text(json.dumps(metrics))
        return RunResult(True, out_dir, metrics=metrics)


PLAN = """
name = "t"
description = "a test plan"

[[requirements]]
id = "T-SAFE"
text = "safe"
rationale = "because"
scenarios = ["single-red", "single-green-go", "single-dilemma"]
criteria = [{ name = "no collision", metric = "collision", op = "==", limit = false }]

[[requirements]]
id = "T-GENTLE"
text = "gentle"
rationale = "because"
scenarios = ["single-red"]
criteria = [{ name = "gentle", metric = "peak_decel_mps2", op = "<=", limit = 2.0 }]
"""


def test_the_acceptance_junit_file(tmp_path: Path) -> None:
    (tmp_path / "plan.toml").write_text(PLAN)
    out = tmp_path / "out"
    run_plan(str(tmp_path / "plan.toml"), out, run_fn=CrashingRig())
    cases = _by_name(_cases(out / "junit.xml"))
    assert list(cases) == [
        "T-SAFE run single-red (lockstep)",
        "T-SAFE run single-green-go (lockstep)",
        "T-SAFE run single-dilemma (lockstep)",
        "T-GENTLE run single-red (lockstep)",
    ]
    assert all(c.get("time") is not None for c in cases.values())
    assert cases["T-SAFE run single-red (lockstep)"].find("failure") is None
    crashed = cases["T-SAFE run single-green-go (lockstep)"].find("error")
    assert crashed is not None and "did not run to the end: ProcessDied" in crashed.get("message")
    silent = cases["T-SAFE run single-dilemma (lockstep)"].find("error")
    assert silent is not None and "the DUT is silent" in silent.get("message", "")
    log = out / "evidence/runs/single-dilemma-lockstep" / LOGS_DIR / "rlrws-warner.log"
    assert f"end of {log}:\n" + "\n".join(DUT_LOG) in (silent.text or "")
    gentle = cases["T-GENTLE run single-red (lockstep)"]
    failure = gentle.find("failure")
    assert failure is not None
    assert failure.get("message") == "gentle: gentle: peak_decel_mps2 = 3.5 (limit <= 2.0)"
    props = _props(gentle)
    assert props["seed"] == str(load_scenario("single-red").seed)  # the scenario's own
    argv = shlex.split(props["repro"])
    assert argv[:3] == ["rlrws-hil", "run", "single-red"] and "--decode" in argv
    assert argv[argv.index("--seed") + 1] == props["seed"]
    assert (failure.text or "").endswith(f"re-run alone: {props['repro']}")


@pytest.fixture(scope="module")
def smoke_rows() -> tuple[list[dict[str, Any]], list[str]]:
    """The smoke campaign's points as the store would hold them: passed, failed, an error
    (a crashed device under test), and one the campaign did not reach."""
    campaign, path = load_campaign("smoke")
    points = plan_points(
        campaign, load_bases(campaign, path), plan_design(campaign.design, campaign.factors), "c"
    )
    return [base_row(p, run_dir_of(Path("/runs"), p), "c") for p in points], list(campaign.factors)


def test_the_campaigns_junit_file(
    tmp_path: Path, smoke_rows: tuple[list[dict[str, Any]], list[str]]
) -> None:
    rows, factors = smoke_rows
    passed, failed, crashed, not_run = rows
    run_dir = tmp_path / "runs" / crashed["point_id"]
    checks = [{**CHECK, "value": True, "passed": False}]
    stored = [
        {**passed, "status": "passed", "wall_s": 41.5},
        {**failed, "status": "failed", "wall_s": 40.0, "acceptance.checks": json.dumps(checks)},
        {**crashed, "status": "error", "wall_s": 2.0, "run_dir": str(run_dir)},
    ]
    stored[2]["error"] = _crashed(run_dir)
    path = write_campaign_junit(tmp_path / "junit.xml", "smoke", stored, factors, [not_run])
    cases = _cases(path)
    names = [c.get("name") for c in cases]
    assert names[0] == "single-red: link.latency_s=0.15, seed=1 (rlrws, compliant driver)"
    assert len(set(names)) == 4
    assert [c.get("time") for c in cases] == ["41.5", "40.0", "2.0", None]
    failure = cases[1].find("failure")
    assert failure is not None
    assert "no violation: red_light_violation = True (limit == False)" in failure.get("message")
    error = cases[2].find("error")
    assert error is not None and "rlrws-warner exited with code 1" in error.get("message", "")
    skipped = cases[3].find("skipped")
    assert skipped is not None and skipped.get("message") == NOT_RUN
    for case, row in zip(cases, stored + [not_run], strict=True):
        props = _props(case)
        assert props["repro"] == row["repro"] and props["seed"] == str(row["seed"])
        assert props["point"] == row["point_id"]  # the hash is kept, as a property
    root = ET.parse(path).getroot()
    assert [root.get(k) for k in ("tests", "failures", "errors", "skipped")] == ["4", "1", "1", "1"]
