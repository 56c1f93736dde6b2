"""`rlrws-hil bench --campaign`: a campaign's throughput against cold runs one after another.

The same single-red points (one per seed) run twice in one bench: as a campaign on an
embedded cluster of two workers (cluster start-up, fork servers and report included in its
wall time), and as a sequential loop of cold `rlrws-hil run --cold-start` processes of each
point's repro command. `campaign_runs_per_hour` is the campaign's points per hour of wall
time (start-up included); `campaign_startup_s` the time to its first row less that run, and
`campaign_steady_runs_per_hour` its rate from the first row to the last;
`campaign_speedup` is the loop's wall time over the campaign's. The loop's files are
compared with the campaign's: `campaign_identical_runs` counts the points whose
metrics.json and trajectory.csv are byte-identical.

Beside them, the CPU of a warm single-red run, every process's own, whole and cut to 15 s
(`hil.campaign.run_cpu`): `run_cpu_s_p50` and `steady_cpu_ms_per_sim_s`, what bounds the rate,
and the same loop with the warner's core in-process (`mil_cpu_s_p50`), the floor under them.

Sixteen points: the campaign's start-up (the cluster, two fork servers importing the rig and
warming the processes' start-up, about 4 s) is a fixed cost that a campaign of eight points
pays for a quarter of its wall time, and real campaigns have hundreds of points.
"""

from __future__ import annotations

import shlex
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from rich.console import Console

from hil.campaign.campaign import run_campaign
from hil.campaign.run_cpu import run_cpu_bench

BENCH_CAMPAIGN = """
name = "bench"
scenarios = ["single-red"]
keep_recording = false
[factors]
seed = {seeds}
"""
POINTS = 16
WORKERS = 2


def run_campaign_bench(out_root: Path | None = None, points: int = POINTS) -> dict[str, Any]:
    """The campaign's and the cold loop's throughput on the same points (see the module)."""
    out_root = Path(out_root or tempfile.mkdtemp(prefix="bench-campaign-"))
    out_root.mkdir(parents=True, exist_ok=True)
    path = out_root / "bench.toml"
    path.write_text(BENCH_CAMPAIGN.format(seeds=list(range(1, points + 1))), encoding="utf-8")
    started = time.monotonic()
    result = run_campaign(path, out_root / "campaign", workers=WORKERS, console=Console(quiet=True))
    campaign_s = time.monotonic() - started
    if result.errors or len(result.rows) != points:
        raise RuntimeError(f"the bench campaign did not run every point: {result.rows}")
    cold_s = 0.0
    identical = 0
    for row in result.rows:
        argv = shlex.split(str(row["repro"]))
        cold_dir = out_root / "cold" / str(row["point_id"])
        t0 = time.monotonic()
        subprocess.run(
            [
                sys.executable,
                "-m",
                "hil.cli.main",
                *argv[1:],
                "--out",
                str(cold_dir),
                "--cold-start",
            ],
            capture_output=True,
            check=False,
        )
        cold_s += time.monotonic() - t0
        warm_dir = Path(str(row["run_dir"]))
        identical += all(
            (cold_dir / name).is_file()
            and (cold_dir / name).read_bytes() == (warm_dir / name).read_bytes()
            for name in ("metrics.json", "trajectory.csv")
        )
    return {
        "campaign_points": points,
        "campaign_workers": WORKERS,
        "campaign_wall_s": round(campaign_s, 1),
        "campaign_runs_per_hour": round(points / campaign_s * 3600, 0),
        "campaign_startup_s": result.throughput["startup_s"],
        "campaign_steady_runs_per_hour": result.throughput["steady_runs_per_hour"],
        "sequential_cold_wall_s": round(cold_s, 1),
        "sequential_cold_runs_per_hour": round(points / cold_s * 3600, 0),
        "campaign_speedup": round(cold_s / campaign_s, 2),
        "campaign_identical_runs": identical,
        **run_cpu_bench(out_root / "run-cpu"),
    }
