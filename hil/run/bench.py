"""The rig's bench: how fast a lockstep run goes and how well a realtime one keeps time
(the `rig` numbers of `rlrws-hil bench`, docs/performance.md).

`python -m hil.run.bench [--out DIR]` prints them as one JSON line. `rlrws-hil bench` runs it
so, in an interpreter of its own: its runs start as `rlrws-hil run` starts one, from a
process that runs no other thread and has opened no Zenoh session (`hil.run.zygote`), which
the bench's own process (its progress display, the bus bench's sessions) is not."""

from __future__ import annotations

import argparse
import functools
import json
import math
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

import hil.writeup.run_report  # noqa: F401 - the rig's imports stay out of the timed run
from hil.run.rig import RigError, run_scenario
from hil.run.zygote import run_launcher
from hil.scenarios import load_scenario


def run_rig_bench(out_root: Path | None = None) -> dict[str, Any]:
    """`measure_rig` in a fresh interpreter (`python -m hil.run.bench`); RigError with the
    end of its output if it fails."""
    argv = [sys.executable, "-m", "hil.run.bench"]
    if out_root is not None:
        argv += ["--out", str(out_root)]
    res = subprocess.run(argv, capture_output=True, text=True, check=False)
    lines = res.stdout.strip().splitlines()
    if res.returncode != 0 or not lines:
        tail = (res.stderr.strip() or res.stdout.strip()).splitlines()[-3:]
        raise RigError(f"the rig bench exited with {res.returncode}: {' / '.join(tail)}")
    return json.loads(lines[-1])  # type: ignore[no-any-return]


def measure_rig(out_root: Path | None = None) -> dict[str, float | str]:
    """`lockstep_realtime_factor` (single-red, processes and start-up included),
    `realtime_pacing_error_ms_p99` and the warning's age at the driver,
    `realtime_warning_age_ms_p99` and `realtime_late_warnings` (20 s of single-red in
    realtime). Runs go to `out_root` (default out/bench-rig). With the warner on a CPU of its
    own while it starts (`hil.run.cpus`), `lockstep_warner_ready_s` says when it was ready, seconds
    after the spawn. The runs start as `rlrws-hil run` starts one (`lockstep_start`: their
    processes forks of a zygote that makes their imports once, `hil.run.zygote.run_launcher`,
    its start-up in the timed run; `cold`, each an interpreter of its own, where none can be
    forked); the rig's own imports (the write-up's, which a run makes after its last grant,
    among them) are made before the clock starts."""
    out_root = Path("out/bench-rig") if out_root is None else out_root

    scenario = load_scenario("single-red")
    # the rig's own time, not its unaided pair's
    run = functools.partial(run_scenario, warner="rlrws", driver=None, seed=None, unaided=False)
    with run_launcher() as launcher:
        start = time.monotonic()
        res = run(scenario, mode="lockstep", out_dir=out_root / "lockstep", launcher=launcher)
        wall = time.monotonic() - start
        if not res.ok:
            raise RigError(f"bench lockstep run failed: {res.error}")
        short = scenario.model_copy(update={"duration_s": 20.0})
        rt = run(short, mode="realtime", out_dir=out_root / "realtime", launcher=launcher)
    if not rt.ok:
        raise RigError(f"bench realtime run failed: {rt.error}")
    pacing = np.asarray(rt.pacing_error_ms) if rt.pacing_error_ms else np.array([math.nan])
    numbers = {
        "lockstep_realtime_factor": round(scenario.duration_s / wall, 2),
        "lockstep_wall_s": round(wall, 2),
        "lockstep_start": "cold" if launcher is None else "zygote",
        "realtime_pacing_error_ms_p99": round(float(np.percentile(pacing, 99)), 3),
        "realtime_warning_age_ms_p99": rt.metrics["warning_age_ms_p99"],
        "realtime_late_warnings": rt.metrics["late_warnings"],
    }
    ready_s = res.placement.get("dut_ready_after_s")
    if ready_s is not None:
        numbers["lockstep_warner_ready_s"] = ready_s
    return numbers


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, help="the runs' folder (default out/bench-rig)")
    args = parser.parse_args(argv)
    print(json.dumps(measure_rig(args.out)), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
