"""The campaign's store: one Parquet part per finished point, merged into results.parquet.

A part is written (to a temporary name, then renamed) by the client as soon as its point's
row arrives, so a killed campaign loses nothing that had finished; `merge` unites the parts
into `results.parquet` at the end of a campaign, when it is interrupted and on `--resume`.
Rows differ in their columns (an error row has no metrics; a metric may be null in one run and
a number in another): the table is the union, a missing value null, and a column whose values
Arrow cannot put in one type (true in one run, 3 in another) is stored as JSON text.
"""

from __future__ import annotations

import json
import os
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

import pyarrow as pa
import pyarrow.parquet as pq

RESULTS_FILE = "results.parquet"
PARTS_DIR = "parts"
FIRST_COLUMNS = (
    "point_id",
    "status",
    "error",
    "scenario",
    "warner",
    "driver",
    "seed",
    "mode",
    "phase",
)
FINISHED = ("passed", "failed")
"""A point with one of these is not run again on `--resume`; an `error` point is."""


def flatten(value: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    """Nested tables' keys joined with `.`; a list becomes its JSON text."""
    out: dict[str, Any] = {}
    for key, item in value.items():
        name = f"{prefix}{key}"
        if isinstance(item, Mapping):
            out.update(flatten(item, f"{name}."))
        elif isinstance(item, list | tuple):
            out[name] = json.dumps(item, sort_keys=True)
        else:
            out[name] = item
    return out


def _column(values: list[Any]) -> pa.Array:
    try:
        return pa.array(values)
    except (pa.ArrowInvalid, pa.ArrowTypeError):
        return pa.array([None if v is None else json.dumps(v) for v in values], pa.string())


def to_table(rows: Iterable[Mapping[str, Any]]) -> pa.Table:
    """Rows as one table: the first columns in their order, the others sorted."""
    rows = list(rows)
    names = {k for row in rows for k in row}
    order = [c for c in FIRST_COLUMNS if c in names] + sorted(names - set(FIRST_COLUMNS))
    return pa.table({name: _column([row.get(name) for row in rows]) for name in order})


class Store:
    """The store of one campaign folder."""

    def __init__(self, out_dir: Path) -> None:
        self.out_dir = out_dir
        self.parts = out_dir / PARTS_DIR
        self.parts.mkdir(parents=True, exist_ok=True)

    def add(self, row: Mapping[str, Any]) -> Path:
        """Write one finished point's row as its part (replacing an earlier attempt's)."""
        path = self.parts / f"{row['point_id']}.parquet"
        tmp = path.with_suffix(".parquet.tmp")
        pq.write_table(to_table([row]), tmp)
        with open(tmp, "rb") as f:
            os.fsync(f.fileno())
        tmp.replace(path)
        return path

    def rows(self) -> dict[str, dict[str, Any]]:
        """Every stored row by point id."""
        out: dict[str, dict[str, Any]] = {}
        for path in sorted(self.parts.glob("*.parquet")):
            try:
                row = pq.read_table(path).to_pylist()[0]
            except (pa.ArrowInvalid, OSError, IndexError):
                continue  # a part torn by a kill mid-rename cannot happen; a foreign file can
            out[row["point_id"]] = row
        return out

    def finished(self) -> dict[str, dict[str, Any]]:
        """The rows of points that need not run again."""
        return {pid: row for pid, row in self.rows().items() if row.get("status") in FINISHED}

    def merge(self, metadata: Mapping[str, str] | None = None) -> Path:
        """Unite the parts into results.parquet (rows by phase, then point id)."""
        rows = sorted(self.rows().values(), key=lambda r: (str(r.get("phase")), r["point_id"]))
        table = to_table(rows)
        if metadata:
            table = table.replace_schema_metadata({k: v for k, v in metadata.items()})
        path = self.out_dir / RESULTS_FILE
        tmp = path.with_suffix(".parquet.tmp")
        pq.write_table(table, tmp)
        tmp.replace(path)
        return path


def read_results(path: Path) -> tuple[list[dict[str, Any]], dict[str, str]]:
    """A results.parquet's rows and its metadata (the campaign's factors, name, throughput)."""
    table = pq.read_table(path)
    meta = {k.decode(): v.decode() for k, v in (table.schema.metadata or {}).items()}
    return table.to_pylist(), meta
