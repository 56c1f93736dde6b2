"""Compare two suite (or campaign) output trees run by run: every run folder's
`metrics.json`, `trajectory.csv` and `warnings.csv` must be byte-identical.

A refactor is shown to keep results by running `make suite` (or `rlrws-hil suite --out DIR`)
before and after it and then

    python tools/compare_runs.py BEFORE_DIR AFTER_DIR [--expect-changed RUN ...] [--files F ...]
        [--ignore-key KEY ...]

A run folder is any folder holding a `metrics.json`, named by its path below the tree's root
(`single-red/proposed`). `--expect-changed` names runs a change is meant to alter; they are
listed with their differences but do not fail the comparison. `--files` compares only some of
the three. `--ignore-key` (repeatable) is for a change that adds a metric and must leave every
other one as it was: metrics.json is then compared without that key, wherever it stands (a
dotted KEY, `warning_quality.green_at_red_s`, names the end of its path: the run's and each
shadow's; a plain one, `green_at_red_s`, every member of that name, a fault's too), and without
the acceptance checks on it; everything else, `acceptance.passed` included, must be equal
(compared as canonical JSON: sorted keys, as metrics.json is written). Exit status: 0 when
every other run is identical in both trees, 1 otherwise, 2 for a bad argument.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

COMPARED = ("metrics.json", "trajectory.csv", "warnings.csv")
METRICS = "metrics.json"


def run_folders(root: Path) -> dict[str, Path]:
    """Every run folder below `root`, by its relative path."""
    return {str(m.parent.relative_to(root)): m.parent for m in sorted(root.rglob("metrics.json"))}


def _ends_with(path: Sequence[str], key: Sequence[str]) -> bool:
    return len(path) >= len(key) and tuple(path[len(path) - len(key) :]) == tuple(key)


def without_keys(value: Any, keys: Sequence[Sequence[str]], path: tuple[str, ...] = ()) -> Any:
    """`value` (parsed metrics.json) without every member whose path of keys (list positions
    aside) ends with one of `keys`, and without the acceptance checks on such a metric."""
    if isinstance(value, list):
        return [without_keys(v, keys, path) for v in value]
    if not isinstance(value, dict):
        return value
    out = {
        k: without_keys(v, keys, (*path, k))
        for k, v in value.items()
        if not any(_ends_with((*path, k), key) for key in keys)
    }
    if path == ("acceptance",) and isinstance(out.get("checks"), list):
        out["checks"] = [
            c
            for c in out["checks"]
            if not (
                isinstance(c, dict)
                and any(_ends_with(str(c.get("metric", "")).split("."), key) for key in keys)
            )
        ]
    return out


def _metrics_text(path: Path, ignore_keys: Sequence[str]) -> str:
    """metrics.json as canonical JSON without `ignore_keys` (ValueError: not JSON)."""
    keys = [k.split(".") for k in ignore_keys]
    data = without_keys(json.loads(path.read_text(encoding="utf-8")), keys)
    return json.dumps(data, sort_keys=True, indent=2)


def _same(a: Path, b: Path, ignore_keys: Sequence[str]) -> bool:
    if a.name != METRICS or not ignore_keys:
        return a.read_bytes() == b.read_bytes()
    return _metrics_text(a, ignore_keys) == _metrics_text(b, ignore_keys)


def differences(
    before: Path,
    after: Path,
    files: Sequence[str] = COMPARED,
    ignore_keys: Sequence[str] = (),
) -> list[str]:
    """The compared files that differ or exist on one side only (metrics.json without
    `ignore_keys`, if any)."""
    out = []
    for name in files:
        a, b = before / name, after / name
        if a.exists() != b.exists():
            out.append(f"{name} only {'before' if a.exists() else 'after'}")
            continue
        if not a.exists():
            continue
        try:
            same = _same(a, b, ignore_keys)
        except ValueError as exc:  # json.JSONDecodeError and UnicodeDecodeError are ValueErrors
            out.append(f"{name} is not JSON ({exc})")
            continue
        if not same:
            out.append(f"{name} differs")
    return out


def compare(
    before: Path,
    after: Path,
    expect_changed: Sequence[str] = (),
    files: Sequence[str] = COMPARED,
    ignore_keys: Sequence[str] = (),
) -> tuple[int, str]:
    """(exit status, report) of comparing two output trees (metrics.json without
    `ignore_keys`, if any)."""
    runs_a, runs_b = run_folders(before), run_folders(after)
    lines, failed, identical = [], False, 0
    for run in sorted(set(runs_a) | set(runs_b)):
        if run not in runs_a or run not in runs_b:
            diff = [f"run only {'before' if run in runs_a else 'after'}"]
        else:
            diff = differences(runs_a[run], runs_b[run], files, ignore_keys)
        if not diff:
            identical += 1
            continue
        expected = run in expect_changed
        failed = failed or not expected
        lines.append(f"{'CHANGED (expected)' if expected else 'DIFFERS'} {run}: {', '.join(diff)}")
    unknown = sorted(set(expect_changed) - set(runs_a) - set(runs_b))
    lines += [f"no such run: {run}" for run in unknown]
    total = len(set(runs_a) | set(runs_b))
    ignoring = f" ({METRICS} without {', '.join(ignore_keys)})" if ignore_keys else ""
    lines.append(f"{identical} of {total} runs identical in {', '.join(files)}{ignoring}")
    return (1 if failed or unknown else 0), "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("before", type=Path, help="the output tree before the change")
    ap.add_argument("after", type=Path, help="the output tree after the change")
    ap.add_argument(
        "--expect-changed", nargs="*", default=[], metavar="RUN", help="runs meant to change"
    )
    ap.add_argument(
        "--files", nargs="+", choices=COMPARED, default=list(COMPARED), help="what to compare"
    )
    ap.add_argument(
        "--ignore-key",
        action="append",
        default=[],
        metavar="KEY",
        help="compare metrics.json without this key and the checks on it (repeatable)",
    )
    args = ap.parse_args(argv)
    bad = [k for k in args.ignore_key if not k or "" in k.split(".")]
    if bad:
        print(f"compare_runs: --ignore-key {bad[0]!r}: not a key name", file=sys.stderr)
        return 2
    for root in (args.before, args.after):
        if not root.is_dir() or not run_folders(root):
            print(f"compare_runs: {root}: no run folder below it", file=sys.stderr)
            return 2
    status, report = compare(
        args.before, args.after, args.expect_changed, args.files, args.ignore_key
    )
    print(report)
    return status


if __name__ == "__main__":
    raise SystemExit(main())
