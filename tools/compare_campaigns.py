"""Compare two campaign folders point by point: the same outcomes for every point both have.

A change to how runs are made (the bus, warm starts, batching) must leave a campaign's outcome
table as it was. This reads each folder's `results.parquet` (or, for a campaign that did not
finish, the per-point `parts/*.parquet`), pairs the rows by what defines a point
(`design_key`: not `point_id`, which hashes the code version too) and compares every other
column but those of the machine and the wall clock (`MACHINE_COLUMNS`: where and how long a
point ran, the warner's measured cycle times and what depends on them).

    python tools/compare_campaigns.py BEFORE_DIR AFTER_DIR

Exit status 0 when every shared point has the same outcome, 1 otherwise (and 2 when the
folders share no point).
"""

from __future__ import annotations

import json
import math
import sys
from collections import Counter
from pathlib import Path
from typing import Any

import pyarrow.parquet as pq

MACHINE_COLUMNS = frozenset(
    {
        "attempts",
        "code_version",
        "cycle_ms_p50",
        "cycle_ms_p99",
        "deadline_misses",
        "placement.dut_cpus",
        "placement.run_cpus",
        "repro",
        "run_dir",
        "wall_s",
        "worker",
        "worker_host",
    }
)
"""Columns that say where, when and how fast a point ran, not what came out of it."""
DESIGN_COLUMNS = ("scenario", "warner", "driver", "seed", "mode", "phase", "case")
FACTOR_PREFIXES = ("driver.params.", "link.")
"""A point is its design columns and its factors' columns (a campaign's factors are scenario
settings: the driver's parameters, the link's) and its faults' specs."""
FAULT_SPEC = ("kind", "start_s", "end_s", "target")
"""What of a row's `faults` (each fault's spec and its scores, JSON) defines the point."""
Key = tuple[tuple[str, str], ...]
"""A point's design: (name, value) pairs (`design_key`)."""


def design_key(row: dict[str, Any]) -> Key:
    """What makes the point: its design and factor columns and its faults' specs, as (name,
    value) pairs; the faults' scores are outcomes, compared as the other columns are."""
    names = [c for c in row if c in DESIGN_COLUMNS or c.startswith(FACTOR_PREFIXES)]
    faults = json.loads(row["faults"]) if row.get("faults") else []
    specs = [{k: fault.get(k) for k in FAULT_SPEC} for fault in faults]
    return (*((c, repr(row[c])) for c in sorted(names)), ("faults", json.dumps(specs)))


def rows_of(folder: Path) -> dict[Key, dict[str, Any]]:
    """The folder's rows by design key: its results table, else the parts of its points."""
    table = folder / "results.parquet"
    files = [table] if table.is_file() else sorted((folder / "parts").glob("*.parquet"))
    if not files:
        raise SystemExit(f"{folder}: no results.parquet and no parts/*.parquet")
    rows: dict[Key, dict[str, Any]] = {}
    for path in files:
        for row in pq.read_table(path).to_pylist():
            key = design_key(row)
            if key in rows:
                raise SystemExit(f"{folder}: two points of one design: {dict(key)}")
            rows[key] = row
    return rows


def _same(a: Any, b: Any) -> bool:
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    return bool(a == b)


def main(argv: list[str]) -> int:
    if len(argv) != 2:
        print(__doc__, file=sys.stderr)
        return 2
    before, after = (rows_of(Path(p)) for p in argv)
    shared = sorted(before.keys() & after.keys())  # design keys
    if not shared:
        print("the folders share no point")
        return 2
    differing: Counter[str] = Counter()
    points = 0
    for point in shared:
        a, b = before[point], after[point]
        columns = (a.keys() | b.keys()) - MACHINE_COLUMNS - {"point_id"}
        diff = [c for c in sorted(columns) if not _same(a.get(c), b.get(c))]
        if diff:
            points += 1
            differing.update(diff)
            if points <= 5:
                shown = ", ".join(f"{c}: {a.get(c)!r} -> {b.get(c)!r}" for c in diff[:4])
                where = {k: v for k, v in point if k in ("scenario", "case", "seed")}
                print(f"DIFF {where}: {shown[:400]}")
    only = len(before) + len(after) - 2 * len(shared)
    statuses = Counter(after[p]["status"] for p in shared)
    print(
        f"{len(shared) - points} of {len(shared)} shared points identical in every outcome column "
        f"({only} in one folder only); statuses {dict(sorted(statuses.items()))}"
    )
    for column, n in differing.most_common(10):
        print(f"  {column}: differs in {n} points")
    return 1 if points else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
