"""tools/compare_runs.py: identical trees pass, a changed byte fails unless expected."""

from __future__ import annotations

import json
from pathlib import Path

from support.tools import load_tool

compare_runs = load_tool("compare_runs")


def _tree(root: Path, trajectory: str) -> Path:
    for run in ("single-red/proposed", "single-red/baseline"):
        d = root / run
        d.mkdir(parents=True)
        (d / "metrics.json").write_text('{"ok": true}\n')
        (d / "warnings.csv").write_text("t_s,u\n1.0,5.0\n")
        (d / "trajectory.csv").write_text(trajectory if run.endswith("proposed") else "t\n")
    return root


def test_identical_trees_pass(tmp_path: Path) -> None:
    a, b = _tree(tmp_path / "a", "t\n0.1\n"), _tree(tmp_path / "b", "t\n0.1\n")
    status, report = compare_runs.compare(a, b)
    assert status == 0
    assert "2 of 2 runs identical" in report


def test_a_changed_byte_fails_unless_expected(tmp_path: Path) -> None:
    a, b = _tree(tmp_path / "a", "t\n0.1\n"), _tree(tmp_path / "b", "t\n0.2\n")
    status, report = compare_runs.compare(a, b)
    assert status == 1
    assert "DIFFERS single-red/proposed: trajectory.csv differs" in report
    status, report = compare_runs.compare(a, b, ["single-red/proposed"])
    assert status == 0
    assert "CHANGED (expected) single-red/proposed" in report


def test_a_missing_run_fails(tmp_path: Path) -> None:
    a, b = _tree(tmp_path / "a", "t\n"), _tree(tmp_path / "b", "t\n")
    (b / "single-red/baseline/metrics.json").unlink()
    status, report = compare_runs.compare(a, b)
    assert status == 1
    assert "run only before" in report


def test_an_empty_tree_is_a_usage_error(tmp_path: Path) -> None:
    (tmp_path / "empty").mkdir()
    assert compare_runs.main([str(tmp_path / "empty"), str(tmp_path / "empty")]) == 2


def test_files_limits_what_is_compared(tmp_path: Path) -> None:
    a, b = _tree(tmp_path / "a", "t\n"), _tree(tmp_path / "b", "t\n")
    (b / "single-red/proposed/metrics.json").write_text('{"ok": true, "new": 1}\n')
    assert compare_runs.compare(a, b)[0] == 1
    status, report = compare_runs.compare(a, b, files=("trajectory.csv", "warnings.csv"))
    assert status == 0
    assert "2 of 2 runs identical in trajectory.csv, warnings.csv" in report


def _metrics(*, new_score: bool, nuisance_s: float = 0.0, passed: bool = True) -> str:
    """A run's metrics.json as the rig writes it, with or without a newly added score (in the
    run's warning quality, its shadow's and its faults', with a check on it)."""
    quality: dict[str, object] = {"false_green_s": 0.0, "nuisance_s": nuisance_s}
    checks = [{"metric": "collision", "op": "==", "limit": False, "passed": True}]
    fault: dict[str, object] = {"kind": "rsu-outage", "false_green_s": 0.0}
    if new_score:
        quality["green_at_red_s"] = 5.0
        fault["green_at_red_s"] = 0.0
        checks.append(
            {"metric": "warning_quality.green_at_red_s", "op": "<=", "limit": 0.0, "passed": passed}
        )
    metrics = {
        "acceptance": {"checks": checks, "passed": passed},
        "faults": [fault],
        "shadows": {"baseline": {"warning_quality": dict(quality)}},
        "warning_quality": quality,
    }
    return json.dumps(metrics, sort_keys=True, indent=2) + "\n"


def _with_metrics(root: Path, text: str) -> Path:
    _tree(root, "t\n")
    (root / "single-red/proposed/metrics.json").write_text(text)
    return root


def test_ignore_key_compares_metrics_without_a_new_score_and_its_checks(tmp_path: Path) -> None:
    a = _with_metrics(tmp_path / "a", _metrics(new_score=False))
    b = _with_metrics(tmp_path / "b", _metrics(new_score=True))
    assert compare_runs.main([str(a), str(b)]) == 1
    status, report = compare_runs.compare(a, b, ignore_keys=("green_at_red_s",))
    assert status == 0, report
    assert "2 of 2 runs identical" in report and "without green_at_red_s" in report
    assert compare_runs.main([str(a), str(b), "--ignore-key", "green_at_red_s"]) == 0
    # a dotted key names the end of a path: the run's and the shadow's quality, not the fault's
    dotted = ("warning_quality.green_at_red_s",)
    assert compare_runs.compare(a, b, ignore_keys=dotted)[0] == 1
    assert compare_runs.compare(a, b, ignore_keys=(*dotted, "faults"))[0] == 0


def test_ignore_key_still_fails_on_any_other_change(tmp_path: Path) -> None:
    a = _with_metrics(tmp_path / "a", _metrics(new_score=False))
    other = _with_metrics(tmp_path / "b", _metrics(new_score=True, nuisance_s=1.0))
    status, report = compare_runs.compare(a, other, ignore_keys=("green_at_red_s",))
    assert status == 1 and "DIFFERS single-red/proposed: metrics.json differs" in report
    # the new check failing turns the run's verdict: that is a change the lead must see
    failing = _with_metrics(tmp_path / "c", _metrics(new_score=True, passed=False))
    assert compare_runs.compare(a, failing, ignore_keys=("green_at_red_s",))[0] == 1


def test_ignore_key_reports_a_metrics_file_that_is_not_json(tmp_path: Path) -> None:
    a = _with_metrics(tmp_path / "a", _metrics(new_score=False))
    b = _with_metrics(tmp_path / "b", "{not json\n")
    status, report = compare_runs.compare(a, b, ignore_keys=("green_at_red_s",))
    assert status == 1 and "metrics.json is not JSON" in report


def test_an_empty_ignore_key_is_a_usage_error(tmp_path: Path) -> None:
    a = _with_metrics(tmp_path / "a", _metrics(new_score=False))
    for key in ("", "warning_quality."):
        assert compare_runs.main([str(a), str(a), "--ignore-key", key]) == 2
