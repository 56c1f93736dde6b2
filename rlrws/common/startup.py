"""A process's start-up with the cyclic garbage collector paused.

What a process imports at its start (NumPy, CasADi, Zenoh, asn1tools, the filter stack, its
own modules) lives as long as the process: hundreds of thousands of objects of which the GC
can free none. With the GC on, every 700 new ones start a collection, every tenth of those
takes in the older ones and now and then a full one walks all of them: 10-13 % of a cold
process's CPU before its node runs, and about a quarter of a warm fork server's start
(`docs/performance.md`, "Rig"). Paused for that and then frozen (`gc.freeze`: no later
collection walks what existed), the process pays for none of it. The few reference cycles
made and dropped meanwhile are frozen with the rest and never freed: the start-up's own
garbage, a bounded amount once per process.
"""

from __future__ import annotations

import contextlib
import gc
import importlib
from collections.abc import Iterator
from typing import NoReturn


@contextlib.contextmanager
def gc_paused() -> Iterator[None]:
    """Run the block with the cyclic GC off; then freeze everything that exists and turn the
    GC on again if it was on."""
    was_enabled = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        gc.freeze()
        if was_enabled:
            gc.enable()


def run_script(module: str) -> NoReturn:
    """A console script: import `module` with the GC paused, then run its `cli` (which ends
    the process)."""
    with gc_paused():
        cli = importlib.import_module(module).cli
    cli()
    raise SystemExit(f"{module}.cli returned")  # a cli ends its process: this is a bug
