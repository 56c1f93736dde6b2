"""A scenario run through the rig in lockstep, as most HIL tests need it, started warm.

The tests' runs start as the suite's and a campaign's do (`hil.campaign.warm_runs`): each in a
fresh fork of one fork server per test process, its processes forks of a zygote, so a run pays
no interpreter start, imports or kernel loading. `warm_run_fn` is that `run_fn`, shared by
every test of the process and ended when the process exits."""

from __future__ import annotations

import atexit
from functools import cache
from pathlib import Path
from typing import Any

from hil.campaign.warm_runs import WarmRuns
from hil.run.rig import RunResult
from hil.scenarios import load_scenario
from hil.scenarios.model import Scenario


@cache
def warm_run_fn() -> WarmRuns:
    """The test process's warm `run_fn` (`run_scenario`'s keywords but `launcher`)."""
    runs = WarmRuns()
    atexit.register(runs.close)
    return runs


def run_ok(
    scenario: str | Path | Scenario, out_dir: Path, *, warner: str | None = None, **options: Any
) -> RunResult:
    """`scenario` (a built-in name, a file or a loaded scenario) with its own driver and seed
    in lockstep, by `warner` (default: the scenario's own), `options` as `run_scenario`'s
    keywords; the test fails with the rig's reason unless it ran to the end."""
    sc = scenario if isinstance(scenario, Scenario) else load_scenario(scenario)
    res = warm_run_fn()(
        sc,
        warner=sc.warner if warner is None else warner,
        driver=None,
        mode="lockstep",
        seed=None,
        out_dir=out_dir,
        **options,
    )
    assert res.ok, res.error
    return res
