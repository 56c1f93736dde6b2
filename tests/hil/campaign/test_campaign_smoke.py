"""The built-in smoke campaign end to end: `rlrws-hil campaign smoke` on an embedded cluster
of two workers, with real runs of single-red. One module-scoped campaign; the tests read its
folder, resume it, and re-run one of its points alone from its repro command."""

from __future__ import annotations

import json
import shlex
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Any

import pytest

from hil.campaign.model import load_campaign
from hil.campaign.search import check_passed
from hil.campaign.store import read_results

pytestmark = pytest.mark.hil
CLI = [sys.executable, "-m", "hil.cli.main"]
ISSUE_COLUMNS = (
    "point_id", "status", "error", "scenario", "warner", "driver", "seed",
    "link.latency_s", "code_version", "wall_s", "run_dir", "repro",
    "red_light_violation", "warning_quality.missed", "acceptance.passed",
)  # fmt: skip


def campaign(*args: str, timeout: float = 600) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [*CLI, "campaign", *args], capture_output=True, text=True, timeout=timeout, check=False
    )


@pytest.fixture(scope="module")
def smoke(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    out = tmp_path_factory.mktemp("smoke")
    junit = out / "junit.xml"
    res = campaign("smoke", "--out", str(out), "--workers", "2", "--junit", str(junit))
    assert res.returncode == 0, res.stdout + res.stderr
    rows, meta = read_results(out / "results.parquet")
    return {"out": out, "rows": rows, "meta": meta, "stdout": res.stdout, "junit": junit}


def test_every_point_is_one_row_with_the_issues_columns(smoke: dict[str, Any]) -> None:
    rows = smoke["rows"]
    design = [r for r in rows if r["phase"] == "design"]
    assert sorted((r["link.latency_s"], r["seed"]) for r in design) == [
        (0.15, 1), (0.15, 2), (3.0, 1), (3.0, 2)
    ]  # fmt: skip
    assert 5 <= len(rows) <= 12
    for r in rows:
        assert all(c in r for c in ISSUE_COLUMNS), set(ISSUE_COLUMNS) - set(r)
        assert r["status"] in ("passed", "failed") and r["error"] is None
        assert r["code_version"].startswith("src-") and r["wall_s"] > 0
        run_dir = Path(r["run_dir"])
        assert run_dir.name == r["point_id"]
        for name in ("metrics.json", "trajectory.csv", "scenario.toml", "figure.png"):
            assert (run_dir / name).is_file(), name
        assert not (run_dir / "recording.mcap").exists()  # smoke: keep_recording = false
        metrics = json.loads((run_dir / "metrics.json").read_text())
        assert r["red_light_violation"] == metrics["red_light_violation"]
        assert r["warning_quality.missed"] == metrics["warning_quality"]["missed"]
        assert r["status"] == ("passed" if metrics["acceptance"]["passed"] else "failed")
    # the scenario's 3 s latency breaks it, 0.15 s does not
    assert {r["status"] for r in design if r["link.latency_s"] == 0.15} == {"passed"}
    assert {r["red_light_violation"] for r in design if r["link.latency_s"] == 3.0} == {True}
    assert "dashboard: http://127.0.0.1:" in smoke["stdout"]
    assert json.loads(smoke["meta"]["factors"]) == ["link.latency_s", "seed"]


def test_the_search_brackets_the_latency_break_point(smoke: dict[str, Any]) -> None:
    breaks = json.loads((smoke["out"] / "breakpoints.json").read_text())
    search = load_campaign("smoke")[0].search
    assert len(breaks) == 1
    b = breaks[0]
    assert b["note"] == "bracketed"
    assert search.low <= b["last_pass"] < b["first_fail"] <= search.high
    assert b["first_fail"] - b["last_pass"] <= search.tolerance
    rows = {r["point_id"]: r for r in smoke["rows"]}
    assert check_passed(rows[b["last_pass_run"]], search.check) is True
    assert check_passed(rows[b["first_fail_run"]], search.check) is False
    assert rows[b["last_pass_run"]]["link.latency_s"] == b["last_pass"]


def test_the_report_and_junit(smoke: dict[str, Any]) -> None:
    out = smoke["out"]
    md = (out / "report.md").read_text()
    for part in (
        "## Envelope",
        "## Break points",
        "## Worst runs",
        "## Throughput",
        "| runs per hour |",  # the throughput table, in words (hil.campaign.report)
    ):
        assert part in md
    assert (out / "report-figures" / "envelope.png").is_file()
    assert (out / "report.html").read_text().count("<img") >= 3
    root = ET.parse(smoke["junit"]).getroot()
    cases = root.findall(".//testcase")
    assert len(cases) == len(smoke["rows"])
    failed = sum(r["status"] == "failed" for r in smoke["rows"])
    assert len(root.findall(".//failure")) == failed > 0


def test_resume_skips_every_finished_point(smoke: dict[str, Any]) -> None:
    res = campaign("smoke", "--out", str(smoke["out"]), "--workers", "1", "--resume")
    assert res.returncode == 0, res.stderr
    rows, meta = read_results(smoke["out"] / "results.parquet")
    throughput = json.loads(meta["throughput"])
    assert throughput["ran now"] == 0
    # nothing to run, so no cluster: no dashboard, no worker, and the report written anew
    assert "every point finished before: no cluster started" in res.stdout
    assert "dashboard:" not in res.stdout and throughput["workers"] == 0
    assert (smoke["out"] / "breakpoints.json").is_file()  # the search, again from the store
    assert {r["point_id"]: r["wall_s"] for r in rows} == {
        r["point_id"]: r["wall_s"] for r in smoke["rows"]
    }


def test_a_points_repro_command_gives_the_same_files_to_the_byte(
    smoke: dict[str, Any], tmp_path: Path
) -> None:
    """The campaign's run (a fork of a warm server) and the repro (a cold `rlrws-hil run` of
    the run folder's scenario file) write byte-identical metrics and trajectory."""
    row = next(r for r in smoke["rows"] if r["status"] == "failed")
    argv = shlex.split(row["repro"])
    assert argv[:2] == ["rlrws-hil", "run"]
    res = subprocess.run(
        [*CLI, *argv[1:], "--out", str(tmp_path)], capture_output=True, text=True, timeout=300
    )
    assert res.returncode == 1, res.stderr  # a failed point fails its acceptance again
    for name in ("metrics.json", "trajectory.csv"):
        assert (tmp_path / name).read_bytes() == (Path(row["run_dir"]) / name).read_bytes(), name
