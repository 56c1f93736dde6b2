"""The console script of the OBU simulator (`pyproject.toml`): its module imported with the
cyclic GC paused (`rlrws.common.startup`), then the module's `cli`."""

from __future__ import annotations

from typing import NoReturn

from rlrws.common.startup import run_script


def obu_sim() -> NoReturn:
    """`obu-sim`: `obu_sim.main`."""
    run_script("obu_sim.main")
