"""The rig's console scripts (`pyproject.toml`): each imports its module with the cyclic GC
paused (`rlrws.common.startup`), then runs the module's `cli`."""

from __future__ import annotations

from typing import NoReturn

from rlrws.common.startup import run_script


def rig() -> NoReturn:
    """`rlrws-hil`: `hil.cli.main`."""
    run_script("hil.cli.main")


def display() -> NoReturn:
    """`rlrws-display`: `hil.display.main`."""
    run_script("hil.display.main")
