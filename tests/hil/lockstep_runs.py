"""A built-in scenario run through the rig in lockstep, as most HIL tests need it."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from hil.rig import RunResult, run_scenario
from hil.scenarios import load_scenario


def run_ok(scenario: str, out_dir: Path, *, warner: str = "rlrws", **options: Any) -> RunResult:
    """`scenario` (a built-in name) with its own driver and seed in lockstep, `options` as
    `run_scenario`'s keywords; the test fails with the rig's reason unless it ran to the end."""
    res = run_scenario(
        load_scenario(scenario),
        warner=warner,
        driver=None,
        mode="lockstep",
        seed=None,
        out_dir=out_dir,
        **options,
    )
    assert res.ok, res.error
    return res
