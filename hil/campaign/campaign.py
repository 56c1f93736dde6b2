"""One campaign end to end: plan, run on the cluster, search, store, report.

Everything is planned and validated before a cluster starts (every point's effective
scenario, the search's ends), so a bad factor path or value costs no run. Without
`--resume` the folder's earlier rows are dropped; with it, points already passed or failed
are not run again (an `error` point is). `results.parquet` and the report are written at the
end, also when the campaign is interrupted, from every row stored so far.
"""

from __future__ import annotations

import json
import os
import shlex
import shutil
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from rich.console import Console

from hil.campaign.design import plan_design
from hil.campaign.execute import RUN_FN, Engine, LazyClient
from hil.campaign.junit_cases import write_campaign_junit
from hil.campaign.model import Campaign, CampaignError, load_campaign
from hil.campaign.points import load_bases, plan_points
from hil.campaign.report import Interrupted, write_report
from hil.campaign.runner import RUNS_DIR, base_row, run_dir_of
from hil.campaign.search import plan_search, run_search
from hil.campaign.store import PARTS_DIR, RESULTS_FILE, Store
from hil.run.unaided import code_version
from hil.writeup.run_folder import say_unfinished, unfinished_runs

BREAKS_FILE = "breakpoints.json"
__all__ = ["CampaignError", "CampaignResult", "run_campaign"]


@dataclass
class CampaignResult:
    out_dir: Path
    rows: list[dict[str, Any]]
    breaks: list[dict[str, Any]]
    interrupted: bool
    report: Path
    throughput: dict[str, Any]

    @property
    def errors(self) -> int:
        return sum(r.get("status") == "error" for r in self.rows)


def default_workers() -> int:
    """One worker per CPU this process may use."""
    return max(
        1, len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1
    )


def run_campaign(
    source: str | Path,
    out_dir: Path | None = None,
    *,
    scheduler: str | None = None,
    workers: int | None = None,
    resume: bool = False,
    junit: Path | None = None,
    console: Console | None = None,
    fn: str = RUN_FN,
) -> CampaignResult:
    """Run a campaign file (or built-in name) into `out_dir` (default out/campaigns/<name>)."""
    console = console or Console()
    campaign, path = load_campaign(source)
    out_dir = (out_dir or Path("out") / "campaigns" / campaign.name).resolve()
    code = code_version()
    bases = load_bases(campaign, path)
    points = plan_points(campaign, bases, plan_design(campaign.design, campaign.factors), code)
    groups = plan_search(campaign, bases, code) if campaign.search else []
    done = Store(out_dir).finished() if resume else {}
    console.print(
        f"campaign {campaign.name}: {len(points)} points"
        + (
            f" and a search over {campaign.search.factor} in {len(groups)} groups"
            if campaign.search
            else ""
        )
        + (f"; {len(done)} finished before" if resume else "")
        + f"; folder {out_dir}"
    )
    say_unfinished_points(
        console, out_dir / RUNS_DIR, {p.point_id for p in points}, done, bool(groups)
    )
    breaks: list[dict[str, Any]] = []
    interrupted = False
    started = time.monotonic()  # from planned to reported: cluster start-up included
    engine: Engine | None = None
    store: Store | None = None
    client = LazyClient(
        scheduler, workers or default_workers(), console, out_dir / "workers" / "pool.log"
    )
    try:
        with client:
            if not resume or any(p.point_id not in done for p in points):
                # the folder's earlier results are cleared only once there is a cluster to
                # run on: a scheduler that cannot be reached leaves them as they were
                client.get()
            store = _start_store(out_dir, resume, path, code, campaign)
            engine = Engine(client, store, out_dir, code, campaign.kept, console, done, fn)
            with engine:
                engine.run(points, "design")
                if campaign.search is not None:
                    breaks = run_search(campaign, groups, code, engine.run)
            if not client.opened:
                console.print("every point finished before: no cluster started")
    except KeyboardInterrupt:
        if store is None:  # before the cluster was up: nothing ran, nothing was cleared
            raise
        interrupted = True
        console.print("[yellow]interrupted[/]: what finished is stored; --resume runs the rest")
    assert store is not None  # the client block made it, or raised
    rows = list(store.rows().values())
    throughput = _throughput(engine, len(rows), client.workers, started, len(done))
    if breaks:
        (out_dir / BREAKS_FILE).write_text(json.dumps(breaks, indent=1), encoding="utf-8")
    else:
        (out_dir / BREAKS_FILE).unlink(missing_ok=True)  # none of the earlier stands
    factors = (["case"] if campaign.cases else []) + list(campaign.factors)
    meta = {
        "campaign": campaign.name,
        "factors": json.dumps(factors),
        "code_version": code,
        "throughput": json.dumps(throughput),
        "interrupted": json.dumps(interrupted),
    }
    store.merge(meta)
    stopped = None
    if interrupted:
        command = ["rlrws-hil", "campaign", str(source), "--out", str(out_dir), "--resume"]
        stopped = Interrupted(len(points), shlex.join(command))
    md, html_path = write_report(
        out_dir,
        _sorted(rows),
        factors,
        breaks,
        throughput,
        campaign.name,
        campaign.report_axes,
        stopped,
    )
    if junit is not None:
        stored = {r["point_id"] for r in rows}
        not_run = [
            base_row(p, run_dir_of(out_dir, p), code) for p in points if p.point_id not in stored
        ]
        searched = [campaign.search.factor] if campaign.search else []
        named = list(dict.fromkeys([*factors, *searched]))
        write_campaign_junit(junit, campaign.name, _sorted(rows), named, not_run)
    return CampaignResult(out_dir, _sorted(rows), breaks, interrupted, html_path, throughput)


def _start_store(out_dir: Path, resume: bool, path: Path, code: str, campaign: Campaign) -> Store:
    """The campaign's store in `out_dir`, its earlier results cleared unless `resume`, and
    `campaign.json` saying what runs now."""
    if not resume:
        shutil.rmtree(out_dir / PARTS_DIR, ignore_errors=True)
        (out_dir / RESULTS_FILE).unlink(missing_ok=True)
    store = Store(out_dir)
    (out_dir / "campaign.json").write_text(
        json.dumps(
            {"file": str(path), "code_version": code, "campaign": campaign.model_dump(mode="json")},
            indent=1,
        ),
        encoding="utf-8",
    )
    return store


def say_unfinished_points(
    console: Console, runs: Path, design: set[str], done: Mapping[str, Any], search: bool
) -> None:
    """Say of each unfinished run in `runs` (a point's folder a killed run left without
    `run.json`) what the campaign does about it: a point not stored as finished runs again
    (the rig clears its folder); the rest is left as it is."""

    def action(folder: Path) -> str:
        point = folder.relative_to(runs).as_posix()
        if point in done:
            return "its point is stored as finished, not run again; left as it is"
        if point in design:
            return "its point runs again"
        if search:
            return "runs again if the search reaches its point, else left as it is"
        return "not a point of this campaign, left as it is"

    say_unfinished(console, unfinished_runs(runs), action)


def _throughput(
    engine: Engine | None, points: int, workers: int, started: float, resumed: int
) -> dict[str, Any]:
    """The report's throughput. `steady_runs_per_hour`: the rows after the first over the
    time from the first row to the last, the rate once the cluster and fork servers are up;
    `startup_s`: from the start to the first row, less that run's own wall time."""
    wall_s = time.monotonic() - started
    tally = engine.tally if engine else None
    ran = tally.ran if tally else 0
    out: dict[str, Any] = {
        "points": points,
        "ran now": ran,
        "finished before (resumed)": resumed,
        "workers": workers,
        "wall_s": round(wall_s, 1),
        "runs_per_hour": round(ran / wall_s * 3600, 1) if ran and wall_s > 0 else 0.0,
        "mean_run_wall_s": None,
        "startup_s": None,
        "steady_runs_per_hour": None,
    }
    if tally and tally.run_wall_s:
        out["mean_run_wall_s"] = round(sum(tally.run_wall_s) / len(tally.run_wall_s), 2)
    if tally and tally.arrivals_s:
        out["startup_s"] = round(tally.arrivals_s[0] - started - tally.first_wall_s, 1)
    if tally and len(tally.arrivals_s) > 1:
        span = tally.arrivals_s[-1] - tally.arrivals_s[0]
        out["steady_runs_per_hour"] = round((len(tally.arrivals_s) - 1) / span * 3600, 1)
    return out


def _sorted(rows: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    return sorted(rows, key=lambda r: (str(r.get("phase")), r["point_id"]))
