"""`rlrws-hil bench --paper-faults`: the built-in `paper-faults` campaign timed end to end.

Opt-in because it is the longest job of the project (every paper simulation x fault case x
seed on two workers). Its wall time counts from planning to the written report, as a user
sees it; `runs_per_hour` is the comparable figure across campaigns of other sizes, and
`wall_s_per_810_points` scales it to the campaign's former size, the unit the throughput
target is written in. The outcome counts let two benches show the campaign judged alike.
"""

from __future__ import annotations

import tempfile
import time
from collections import Counter
from collections.abc import Callable
from pathlib import Path
from typing import Any

from rich.console import Console

from hil.campaign.campaign import run_campaign

WORKERS = 2
TARGET_POINTS = 810
"""The point count the throughput target was set for (six simulations x 45 cases x 3 seeds)."""


def run_paper_faults_bench(
    out_root: Path | None = None, clock: Callable[[], float] = time.monotonic
) -> dict[str, Any]:
    """Run `paper-faults` on two workers into a temporary folder and time it."""
    out_root = Path(out_root or tempfile.mkdtemp(prefix="bench-paper-faults-"))
    started = clock()
    result = run_campaign(
        "paper-faults", out_root / "paper-faults", workers=WORKERS, console=Console(quiet=True)
    )
    wall_s = clock() - started
    points = len(result.rows)
    statuses = Counter(str(row.get("status")) for row in result.rows)
    return {
        "points": points,
        "workers": WORKERS,
        "wall_s": wall_s,
        "runs_per_hour": points / wall_s * 3600.0,
        "wall_s_per_810_points": wall_s * TARGET_POINTS / points if points else float("nan"),
        "outcomes": dict(sorted(statuses.items())),
        "interrupted": result.interrupted,
    }
