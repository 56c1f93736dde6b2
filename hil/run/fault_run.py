"""One scenario run with one more fault, its outcome printed as JSON: the quick way to see
what a fault kind does (`python -m hil.run.fault_run SCENARIO KIND --start S`)."""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from hil.run.rig import run_scenario
from hil.scenarios import load_scenario
from hil.scenarios.loader import with_fault
from hil.suite.matrix import RunFn
from rlrws.common.input_errors import OneLineParser


def run_with_fault(
    scenario: str,
    kind: str,
    start_s: float,
    duration_s: float | None = None,
    target: int | str | None = None,
    params: dict[str, Any] | None = None,
    out_dir: Path | None = None,
    run_fn: RunFn = run_scenario,
) -> dict[str, Any]:
    """Run `scenario` (a built-in name or a file) in lockstep with one more fault and return
    its outcome with the run's violation and peak deceleration (RigError if the run fails);
    `run_fn` runs it (`run_scenario`'s keywords: a warm `hil.campaign.warm_runs.WarmRuns`)."""
    table: dict[str, Any] = {"kind": kind, "start_s": start_s, "params": params or {}}
    if duration_s is not None:
        table["duration_s"] = duration_s
    if target is not None:
        table["target"] = target
    sc = with_fault(load_scenario(scenario), table, f"{scenario} + {kind}")
    out = out_dir or Path(tempfile.mkdtemp(prefix=f"fault-{kind}-"))
    result = run_fn(sc, warner=sc.warner, driver=None, mode="lockstep", seed=None, out_dir=out)
    if not result.ok:
        raise RuntimeError(f"{sc.name} with {kind}: {result.error}")
    metrics = json.loads((out / "metrics.json").read_text())
    return {
        "scenario": sc.name,
        **metrics["faults"][-1],
        "red_light_violation": metrics["red_light_violation"],
        "collision": metrics["collision"],
        "peak_decel_mps2": metrics["peak_decel_mps2"],
        "run_dir": str(out),
    }


def parse_param(text: str) -> tuple[str, Any]:
    key, sep, value = text.partition("=")
    if not sep:
        raise argparse.ArgumentTypeError(f"--param {text!r}: give KEY=VALUE")
    try:
        return key, json.loads(value)
    except json.JSONDecodeError:
        return key, value


def main(argv: Sequence[str] | None = None) -> int:
    ap = OneLineParser(
        prog="python -m hil.run.fault_run",
        description="Run one scenario with one fault; print its outcome as JSON.",
    )
    ap.add_argument("scenario")
    ap.add_argument("kind")
    ap.add_argument("--start", type=float, default=0.0, help="start_s")
    ap.add_argument("--duration", type=float, help="duration_s (default: to the end)")
    ap.add_argument("--target", help="signal group or link")
    ap.add_argument("--param", type=parse_param, action="append", default=[], help="KEY=VALUE")
    ap.add_argument("--out", type=Path, help="the run's folder")
    args = ap.parse_args(argv)
    target: int | str | None = args.target
    if isinstance(target, str) and target.isdigit():
        target = int(target)
    outcome = run_with_fault(
        args.scenario, args.kind, args.start, args.duration, target, dict(args.param), args.out
    )
    json.dump(outcome, sys.stdout, indent=1)
    print()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
