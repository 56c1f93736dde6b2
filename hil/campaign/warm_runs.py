"""Runs one after another from a warm fork server: the suite's, acceptance's and the tests'.

`WarmRuns` is a `run_fn` (`hil.run.rig.run_scenario`'s keywords) that starts each run as a
campaign starts its points: in a fresh fork of one fork server (`hil.campaign.forkserver`, the
rig's imports and a warner core's warm-up done once), which forks a zygote first and starts
the run's processes from it (`hil.run.zygote`: the hub, the recorder, rsu-sim, obu-sim and
the warner without an interpreter start or imports, the warner's numba kernels loaded). Each
process is still a fresh process of the unmodified warner or simulator, from the same entry
point and the same settings file as a cold start, so in lockstep a warm run gives the files a
cold one gives, to the byte (`tools/compare_runs.py`).

The server is started on the first run and again when the environment it was started with
has changed (a plugin put on `PYTHONPATH` is on the new server's path) or it died; each run
happens in the caller's working directory. What the run raised is raised here; a run whose
process crashed is a `RigError` with the end of the server's log.
"""

from __future__ import annotations

import os
import shutil
import tempfile
from pathlib import Path
from typing import Any

from hil.campaign.forkserver import ForkServer
from hil.run.rig import RigError, RunResult
from hil.run.zygote import Zygote

RUN_FN = "hil.campaign.warm_runs:run_in_fork"
LOG_TAIL_LINES = 20
"""How much of the server's log a crashed run's error quotes."""


def run_in_fork(cwd: str, scenario: Any, options: dict[str, Any]) -> RunResult | BaseException:
    """In a fork of the server: the run, its processes forks of a zygote forked first (before
    SUMO and the bus start a thread); what it raised is returned, to be raised by the caller."""
    from hil.run.rig import run_scenario

    os.chdir(cwd)
    try:
        with Zygote.start() as zygote:
            return run_scenario(scenario, **options, launcher=zygote)
    except Exception as exc:  # noqa: BLE001 - the caller's to raise
        return exc


class WarmRuns:
    """A `run_fn` whose runs start warm (see the module's docstring); `close` ends its server."""

    def __init__(self) -> None:
        self._dir = Path(tempfile.mkdtemp(prefix="rlrws-warm-runs-"))
        self._server: ForkServer | None = None
        self._env: dict[str, str] = {}

    def __call__(self, scenario: Any, **options: Any) -> RunResult:
        code, outcome = self._ready().call(RUN_FN, os.getcwd(), scenario, options)
        if code == 130:
            raise KeyboardInterrupt
        if isinstance(outcome, BaseException):
            raise outcome
        if not isinstance(outcome, RunResult):
            how = f"killed by signal {-code}" if code < 0 else f"exit code {code}"
            raise RigError(f"the run's process crashed ({how}): {self._log_tail()}")
        return outcome

    def _ready(self) -> ForkServer:
        env = dict(os.environ)
        if self._server is not None and (not self._server.alive() or env != self._env):
            self._server.close()
            self._server = None
        if self._server is None:
            self._server = ForkServer(self._dir / "forkserver.log", self._dir / "tmp")
            self._env = env
        return self._server

    def _log_tail(self) -> str:
        try:
            lines = (self._dir / "forkserver.log").read_text(errors="replace").splitlines()
        except OSError:
            return "no log"
        return "\n".join(lines[-LOG_TAIL_LINES:])

    def close(self) -> None:
        if self._server is not None:
            self._server.close()
            self._server = None
        shutil.rmtree(self._dir, ignore_errors=True)

    def __enter__(self) -> WarmRuns:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
