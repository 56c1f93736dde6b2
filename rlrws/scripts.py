"""The console scripts of the warner's processes (`pyproject.toml`): each imports its module
with the cyclic GC paused (`rlrws.common.startup`), then runs the module's `cli`."""

from __future__ import annotations

from typing import NoReturn

from rlrws.common.startup import run_script


def warner() -> NoReturn:
    """`rlrws-warner`: `rlrws.app.main`."""
    run_script("rlrws.app.main")


def recorder() -> NoReturn:
    """`rlrws-record`: `rlrws.bus.recorder`."""
    run_script("rlrws.bus.recorder")
