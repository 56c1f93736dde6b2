"""One point, run where it lands: its folder, its scenario file, the rig, its store row.

`run_point` is what a fork of the worker's fork server (`hil.campaign.forkserver`) calls:
it writes the effective scenario as `<run_dir>/scenario.toml`, loads that file as
`rlrws-hil run` would, runs it with `hil.run.rig.run_scenario` (its own run id, loopback port,
processes and CPU placement; the processes start warm, forks of a zygote forked first:
`hil.run.zygote`) and returns the store row. The `repro` command re-runs the
point alone from the same file; in lockstep it gives the same files to the byte.
"""

from __future__ import annotations

import socket
import time
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import tomli_w

from hil.campaign.model import Kept
from hil.campaign.points import Point
from hil.campaign.store import flatten
from hil.run.zygote import Zygote
from hil.scenarios.loader import load_scenario
from hil.suite.repro import run_command

SCENARIO_FILE = "scenario.toml"
RUNS_DIR = "runs"


def run_dir_of(out_root: Path, point: Point) -> Path:
    return out_root / RUNS_DIR / point.point_id


def repro_command(point: Point, run_dir: Path) -> str:
    """The command that re-runs the point alone (`--out DIR` puts its files elsewhere)."""
    return run_command(
        str(run_dir / SCENARIO_FILE),
        warner=point.warner,
        driver=point.driver,
        seed=point.seed,
        mode=point.mode,
    )


def base_row(point: Point, run_dir: Path, code: str) -> dict[str, Any]:
    """The columns every row has, whatever came of the run."""
    return {
        "point_id": point.point_id,
        "phase": point.phase,
        "scenario": point.scenario,
        "warner": point.warner,
        "driver": point.driver,
        "seed": point.seed,
        "mode": point.mode,
        **point.factors,
        **point.extra,
        "code_version": code,
        "run_dir": str(run_dir),
        "repro": repro_command(point, run_dir),
    }


def status_of(metrics: Mapping[str, Any]) -> str:
    acceptance = metrics.get("acceptance") or {}
    return "passed" if acceptance.get("passed") else "failed"


def run_point(point: Point, out_root: Path, code: str, kept: Kept) -> dict[str, Any]:
    """Run one point in this process and return its row (an exception is an `error` row)."""
    from hil.run.rig import run_scenario

    run_dir = run_dir_of(out_root, point).resolve()
    row = base_row(point, run_dir, code)
    row["worker_host"] = socket.gethostname()
    started = time.monotonic()
    try:
        run_dir.mkdir(parents=True, exist_ok=True)
        path = run_dir / SCENARIO_FILE
        path.write_text(tomli_w.dumps(dict(point.scenario_data)), encoding="utf-8")
        scenario = load_scenario(path)
        with Zygote.start() as zygote:  # before SUMO and the bus start any thread
            result = run_scenario(
                scenario,
                warner=point.warner,
                driver=point.driver,
                mode=point.mode,
                seed=point.seed,
                out_dir=run_dir,
                record=kept.recording,
                figure=kept.figure,
                launcher=zygote,
            )
    except Exception as exc:  # noqa: BLE001 - any failure of the rig is this point's error
        wall_s = round(time.monotonic() - started, 3)
        return {**row, "status": "error", "error": f"{type(exc).__name__}: {exc}", "wall_s": wall_s}
    row["wall_s"] = round(time.monotonic() - started, 3)
    row["placement.dut_cpus"] = str(result.placement.get("dut_cpus"))
    row["placement.run_cpus"] = str(result.placement.get("run_cpus"))
    if not result.ok:
        return {**row, "status": "error", "error": result.error or "no reason given"}
    # metrics.json's own scenario, warner, driver, seed and mode are the point's
    return {**flatten(result.metrics), **row, "status": status_of(result.metrics), "error": None}
