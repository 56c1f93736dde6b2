"""tools/compare_campaigns.py: points paired by design, machine columns left out."""

from __future__ import annotations

import json
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq
import pytest
from support.tools import load_tool

compare_campaigns = load_tool("compare_campaigns")


def _row(seed: int, **changes: object) -> dict[str, object]:
    fault = {"kind": "spat-frozen", "start_s": 15.0, "end_s": 35.0, "target": None, "hits": 3}
    row: dict[str, object] = {
        "point_id": f"id-{seed}", "scenario": "single-red", "warner": "rlrws", "seed": seed,
        "link.latency_s": 0.15, "faults": json.dumps([fault]), "status": "passed",
        "red_light_violation": False, "wall_s": 1.5, "code_version": "src-a",
    }  # fmt: skip
    return {**row, **changes}


def _folder(root: Path, rows: list[dict[str, object]], *, parts: bool = False) -> Path:
    root.mkdir()
    if parts:
        (root / "parts").mkdir()
        for i, row in enumerate(rows):
            pq.write_table(pa.Table.from_pylist([row]), root / "parts" / f"{i}.parquet")
    else:
        pq.write_table(pa.Table.from_pylist(rows), root / "results.parquet")
    return root


def test_the_same_outcomes_on_other_code_and_machines_are_identical(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    a = _folder(tmp_path / "a", [_row(1), _row(2)])
    later = [_row(s, point_id=f"other-{s}", wall_s=9.0, code_version="src-b") for s in (2, 1)]
    b = _folder(tmp_path / "b", later, parts=True)
    assert compare_campaigns.main([str(a), str(b)]) == 0
    assert "2 of 2 shared points identical" in capsys.readouterr().out


def test_a_changed_outcome_or_fault_score_fails_naming_the_column(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    scored = json.loads(str(_row(2)["faults"]))
    scored[0]["hits"] = 4
    a = _folder(tmp_path / "a", [_row(1), _row(2)])
    b = _folder(
        tmp_path / "b", [_row(1, red_light_violation=True), _row(2, faults=json.dumps(scored))]
    )
    assert compare_campaigns.main([str(a), str(b)]) == 1
    out = capsys.readouterr().out
    assert "0 of 2 shared points identical" in out
    assert "red_light_violation: differs in 1 points" in out and "faults: differs in 1" in out


def test_folders_without_a_shared_point_are_a_usage_error(tmp_path: Path) -> None:
    a = _folder(tmp_path / "a", [_row(1)])
    b = _folder(tmp_path / "b", [_row(2)])
    assert compare_campaigns.main([str(a), str(b)]) == 2
