"""Runs one after another from a warm fork server: the suite's, acceptance's and the tests'.

`WarmRuns` is a `run_fn` (`hil.run.rig.run_scenario`'s keywords) that starts each run as a
campaign starts its points: in a fresh fork of one fork server (`hil.campaign.forkserver`, the
rig's imports and a warner core's warm-up done once), which forks a zygote first and starts
the run's processes from it (`hil.run.zygote`: the hub, the recorder, rsu-sim, obu-sim and
the warner without an interpreter start or imports, the warner's core warmed up). Each
process is still a fresh process of the unmodified warner or simulator, from the same entry
point and the same settings file as a cold start, so in lockstep a warm run gives the files a
cold one gives, to the byte (`tools/compare_runs.py`).

Each run takes the caller's working directory and environment, so its processes get what a
cold run's would. The server is started on the first run, and again when it died or when the
caller's `PYTHON*` variables have changed: those act when an interpreter starts (a plugin put
on `PYTHONPATH` is on the new server's path), which a fork of a running one cannot take. What
the run raised is raised here, and what its rig wrote on stderr is written on the caller's; a
run whose process crashed is a `RigError` with the end of the server's log.
"""

from __future__ import annotations

import os
import shutil
import sys
import tempfile
from pathlib import Path
from typing import Any

from hil.campaign.forkserver import ForkServer
from hil.run.rig import RigError, RunResult
from hil.run.zygote import Zygote
from rlrws.bus.process_exit import PARENT_ENV

RUN_FN = "hil.campaign.warm_runs:run_in_fork"
LOG_FILE = "forkserver.log"
LOG_TAIL_LINES = 20
"""How much of the server's log a crashed run's error quotes."""


def run_in_fork(
    cwd: str, env: dict[str, str], scenario: Any, options: dict[str, Any]
) -> RunResult | BaseException:
    """In a fork of the server: the run in the caller's folder and environment, its processes
    forks of a zygote forked first (before SUMO and the bus start a thread); what it raised is
    returned, to be raised by the caller."""
    from hil.run.rig import run_scenario

    os.chdir(cwd)
    os.environ.clear()
    os.environ.update(env)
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
        self._interpreter: dict[str, str] = {}

    def __call__(self, scenario: Any, **options: Any) -> RunResult:
        env = {k: v for k, v in os.environ.items() if k != PARENT_ENV}
        server = self._ready(env)
        start = self._log_size()
        try:
            code, outcome = server.call(RUN_FN, os.getcwd(), env, scenario, options)
        finally:
            self._relay_log(start)
        if code == 130:
            raise KeyboardInterrupt
        if isinstance(outcome, BaseException):
            raise outcome
        if not isinstance(outcome, RunResult):
            how = f"killed by signal {-code}" if code < 0 else f"exit code {code}"
            raise RigError(f"the run's process crashed ({how}): {self._log_tail()}")
        return outcome

    def _ready(self, env: dict[str, str]) -> ForkServer:
        """The server, started anew if it died or the interpreter's variables changed."""
        interpreter = {k: v for k, v in env.items() if k.startswith("PYTHON")}
        if self._server is not None and (
            not self._server.alive() or interpreter != self._interpreter
        ):
            self._server.close()
            self._server = None
        if self._server is None:
            self._server = ForkServer(self._dir / LOG_FILE, self._dir / "tmp")
            self._interpreter = interpreter
        return self._server

    def _log_size(self) -> int:
        try:
            return (self._dir / LOG_FILE).stat().st_size
        except OSError:
            return 0

    def _relay_log(self, start: int) -> None:
        """What the run's rig wrote on stderr (the server's log from `start`), on this
        process's stderr, as a cold run in this process would have written it."""
        try:
            with (self._dir / LOG_FILE).open("rb") as log:
                log.seek(start)
                text = log.read().decode(errors="replace")
        except OSError:
            return
        if text:
            sys.stderr.write(text)
            sys.stderr.flush()

    def _log_tail(self) -> str:
        try:
            lines = (self._dir / LOG_FILE).read_text(errors="replace").splitlines()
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
