"""Runs that several tests read, made once per test session.

A lockstep run of a scenario costs seconds of CPU in five processes; tests in different files
that need the same run (the same scenario, warner and options) read one. The first test that
asks makes it, under a file lock, into a folder of the session's shared temporary directory;
every other test, in this process or in another pytest-xdist worker, waits on the lock and
reads what it left. Its folder is shared: a test reads it and writes its own files elsewhere.

A run that did not come to an end fails every test that asks for it, with the rig's reason,
without being tried again.
"""

from __future__ import annotations

import fcntl
import hashlib
import inspect
import json
import os
import pickle
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any, TypeVar

import pytest

from hil.run.rig import RunResult, run_scenario
from hil.scenarios import load_scenario
from hil.scenarios.model import Scenario
from support.lockstep_runs import run_ok

T = TypeVar("T")
RESULT_FILE = "result.pickle"
WORKER_ENV = "PYTEST_XDIST_WORKER"
_DEFAULTS = {
    name: p.default
    for name, p in inspect.signature(run_scenario).parameters.items()
    if p.default is not inspect.Parameter.empty
}
"""`run_scenario`'s options with their defaults."""


class SharedFailure(Exception):
    """What the first maker of a shared value raised, for every test that asks after it."""


def session_root(factory: pytest.TempPathFactory) -> Path:
    """The session's temporary directory that every xdist worker sees (a worker's own base
    is a folder of it, `popen-gwN`)."""
    base = factory.getbasetemp()
    return base.parent if os.environ.get(WORKER_ENV) else base


def run_key(scenario: Scenario, warner: str | None, options: Mapping[str, Any]) -> str:
    """The key of a lockstep run: the scenario's content, the warner (None: the scenario's)
    and the options, those left out taken at `run_scenario`'s defaults, so that leaving one
    out and giving its default are one run."""
    args = {**_DEFAULTS, **options, "warner": scenario.warner if warner is None else warner}
    body = json.dumps(
        {"scenario": scenario.model_dump(mode="json"), "options": args},
        sort_keys=True,
        default=repr,
    )
    return f"{scenario.name}-{hashlib.sha256(body.encode()).hexdigest()[:12]}"


class SharedRuns:
    """Values made once per session under `root`, one folder and one lock file per key."""

    def __init__(self, root: Path) -> None:
        self.root = root
        root.mkdir(parents=True, exist_ok=True)

    def get(self, key: str, make: Callable[[Path], T]) -> T:
        """The value of `key`: made now by `make(folder)` if no test made it before (pickled
        beside its files), else read; what `make` raised fails every later test that asks."""
        folder = self.root / key
        done = folder / RESULT_FILE
        with (self.root / f"{key}.lock").open("a") as lock:
            fcntl.flock(lock, fcntl.LOCK_EX)
            if not done.exists():
                folder.mkdir(exist_ok=True)  # a worker that died while making it left one
                try:
                    value: Any = make(folder)
                except BaseException as exc:
                    done.write_bytes(pickle.dumps(SharedFailure(f"{key} failed: {exc!r}")))
                    raise
                done.write_bytes(pickle.dumps(value))
                return value
        value = pickle.loads(done.read_bytes())
        if isinstance(value, SharedFailure):
            pytest.fail(str(value))
        return value

    def run_ok(
        self, scenario: str | Path | Scenario, *, warner: str | None = None, **options: Any
    ) -> RunResult:
        """`support.lockstep_runs.run_ok(scenario, folder, warner=warner, **options)` once per
        session for each `run_key`: its RunResult, `out_dir` the shared folder."""
        sc = scenario if isinstance(scenario, Scenario) else load_scenario(scenario)
        return self.get(
            run_key(sc, warner, options),
            lambda folder: run_ok(sc, folder, warner=warner, **options),
        )
