"""The store: a part per finished point, merged into one table of every column."""

from __future__ import annotations

import json
from pathlib import Path

import pyarrow.parquet as pq

from hil.campaign.store import Store, flatten, read_results, to_table


def test_flatten_joins_nested_keys_and_keeps_lists_as_json() -> None:
    flat = flatten({"a": 1, "q": {"missed": False, "deep": {"x": 2.5}}, "checks": [{"n": 1}]})
    assert flat == {"a": 1, "q.missed": False, "q.deep.x": 2.5, "checks": '[{"n": 1}]'}


def test_rows_of_different_columns_and_types_make_one_table() -> None:
    rows = [
        {"point_id": "b", "status": "passed", "stop_gap_m": None, "odd": True},
        {"point_id": "a", "status": "error", "error": "boom", "odd": 3},
        {"point_id": "c", "status": "failed", "stop_gap_m": 1.5},
    ]
    table = to_table(rows)
    assert table.column_names[:3] == ["point_id", "status", "error"]
    assert table.column("stop_gap_m").to_pylist() == [None, None, 1.5]
    assert table.column("odd").to_pylist() == ["true", "3", None]  # no one Arrow type: JSON


def test_parts_survive_and_merge_with_resume_semantics(tmp_path: Path) -> None:
    store = Store(tmp_path)
    store.add({"point_id": "p1", "status": "passed", "phase": "design", "x": 1.0})
    store.add({"point_id": "p2", "status": "error", "phase": "design", "error": "crash"})
    store.add({"point_id": "p3", "status": "failed", "phase": "search", "x": 2.0})
    again = Store(tmp_path)  # a new process after a kill
    assert set(again.rows()) == {"p1", "p2", "p3"}
    assert set(again.finished()) == {"p1", "p3"}  # an error point runs again on --resume
    again.add({"point_id": "p2", "status": "passed", "phase": "design", "x": 3.0})
    path = again.merge({"factors": json.dumps(["x"])})
    rows, meta = read_results(path)
    assert [r["point_id"] for r in rows] == ["p1", "p2", "p3"]
    assert [r["status"] for r in rows] == ["passed", "passed", "failed"]
    assert json.loads(meta["factors"]) == ["x"]
    assert pq.read_table(path).num_rows == 3
    assert not list(tmp_path.rglob("*.tmp"))
