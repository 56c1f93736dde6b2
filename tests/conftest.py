"""Fixtures every test folder may use: the session's shared runs (`support.shared_runs`)."""

from __future__ import annotations

import gc

import pytest
from support.shared_runs import SharedRuns, session_root


@pytest.fixture(scope="session")
def shared_runs(tmp_path_factory: pytest.TempPathFactory) -> SharedRuns:
    """Runs made once per session, in every xdist worker alike."""
    return SharedRuns(session_root(tmp_path_factory) / "shared-runs")


YOUNG_GC_THRESHOLD = 10_000
"""Allocations between two collections of the cyclic GC's youngest generation in a test process
(Python's default: 700)."""


def pytest_collection_finish(session: pytest.Session) -> None:
    """The collected session (the test modules, what they import, the items) frozen out of the
    cyclic GC, and its youngest generation collected every `YOUNG_GC_THRESHOLD` allocations:
    the tests allocate a great deal, and every full collection scanned the whole collected heap
    again. The in-process tests (`-m "not hil and not processes"`, four workers) spent 23 s of
    CPU in the GC, 19 s with the freeze alone, 12-13.5 s so (`gc.callbacks`; one, one, two runs)."""
    gc.collect()
    gc.freeze()
    gc.set_threshold(YOUNG_GC_THRESHOLD, *gc.get_threshold()[1:])


@pytest.hookimpl(tryfirst=True)
def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    """The tests of a module that use a module-scoped fixture run on one xdist worker
    (`--dist loadgroup`), so that the fixture (a run, a chain of processes) is made once;
    every other test goes to whichever worker is free. Before xdist's own hook, which reads
    the groups."""
    for item in items:
        defs = getattr(item, "_fixtureinfo", None)
        if defs is None:
            continue
        scopes = {d.scope for fixture in defs.name2fixturedefs.values() for d in fixture}
        if "module" in scopes:
            item.add_marker(pytest.mark.xdist_group(item.nodeid.split("::")[0]))
