"""The console script of the RSU simulator (`pyproject.toml`): its module imported with the
cyclic GC paused (`rlrws.common.startup`), then the module's `cli`."""

from __future__ import annotations

from typing import NoReturn

from rlrws.common.startup import run_script


def rsu_sim() -> NoReturn:
    """`rsu-sim`: `rsu_sim.main`."""
    run_script("rsu_sim.main")
