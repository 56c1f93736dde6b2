"""The rig's child processes: started through the same entry points a user runs.

The rig never imports the warner: it starts `rlrws-warner --config FILE` (and the simulators,
the recorder) as separate processes, keeps their output in log files, and turns a process that
dies into an error naming it and quoting the end of its log, so a run fails with the reason
instead of hanging.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from collections.abc import Collection
from dataclasses import dataclass, field
from pathlib import Path

from rlrws.bus.process_exit import PARENT_ENV


class ProcessDied(RuntimeError):
    """A child process exited while the run still needed it."""


def entry_point(script: str, module: str) -> list[str]:
    """argv prefix for a console script of this project, from the running interpreter's venv.

    Falls back to `python -m module` so a checkout without installed scripts works.
    """
    path = Path(sys.executable).with_name(script)
    if path.exists():
        return [str(path)]
    return [sys.executable, "-m", module]


@dataclass
class ManagedProcess:
    """One child process with its log file."""

    name: str
    argv: list[str]
    log_path: Path
    env: dict[str, str] = field(default_factory=dict)
    _proc: subprocess.Popen[bytes] | None = None
    _terminated: bool = False

    def start(self) -> None:
        self.log_path.parent.mkdir(parents=True, exist_ok=True)
        log = self.log_path.open("wb")
        # The child dies with the rig (it arms that itself: `die_with_parent`). No
        # preexec_fn, so the spawn can use vfork instead of copying the rig's address space.
        env = {
            **os.environ,
            **self.env,
            "PYTHONUNBUFFERED": "1",
            PARENT_ENV: str(os.getpid()),
        }
        self._proc = subprocess.Popen(
            self.argv, stdout=log, stderr=subprocess.STDOUT, env=env, start_new_session=True
        )
        log.close()

    @property
    def pid(self) -> int:
        """The running process's id (RuntimeError before `start`)."""
        if self._proc is None:
            raise RuntimeError(f"{self.name} has not been started")
        return self._proc.pid

    def alive(self) -> bool:
        return self._proc is not None and self._proc.poll() is None

    def log_tail(self, lines: int = 15) -> str:
        try:
            text = self.log_path.read_text(encoding="utf-8", errors="replace")
        except OSError:
            return "(no log)"
        return "\n".join(text.splitlines()[-lines:])

    def died(self) -> str:
        """How the process ended: its exit code and the end of its log."""
        code = self._proc.returncode if self._proc is not None else None
        return f"{self.name} exited with code {code}; end of {self.log_path}:\n{self.log_tail()}"

    def check(self) -> None:
        """Raise ProcessDied if the process has exited."""
        if self._proc is not None and self._proc.poll() is not None:
            raise ProcessDied(self.died())

    def terminate(self) -> None:
        """Send SIGTERM once (no wait): `stop` then waits, so a group stops all at once. A
        second SIGTERM could land after the child restored the default handler on its way
        out and kill it mid-exit."""
        if self._proc is not None and not self._terminated and self._proc.poll() is None:
            self._terminated = True
            self._proc.send_signal(signal.SIGTERM)

    def stop(self, timeout_s: float = 3.0) -> int | None:
        """SIGTERM, then SIGKILL after `timeout_s`; returns the exit code."""
        if self._proc is None:
            return None
        self.terminate()
        deadline = time.monotonic() + timeout_s
        while self._proc.poll() is None and time.monotonic() < deadline:
            time.sleep(0.005)
        if self._proc.poll() is None:
            self._proc.kill()
            self._proc.wait()
        return self._proc.returncode


@dataclass
class ProcessGroup:
    """The processes of one run: started together, checked together, stopped in reverse."""

    processes: list[ManagedProcess] = field(default_factory=list)

    def start(self, proc: ManagedProcess) -> None:
        proc.start()
        self.processes.append(proc)

    def check(self) -> None:
        for proc in self.processes:
            proc.check()

    def stop(self, last: Collection[str] = ()) -> dict[str, int | None]:
        """Stop every process at once, then those named in `last` (a recorder, which drains
        what is still in flight itself before it closes its file)."""
        ordered = [p for p in reversed(self.processes) if p.name not in last]
        tail = [p for p in self.processes if p.name in last]
        for proc in ordered:
            proc.terminate()
        codes = {p.name: p.stop() for p in ordered}
        codes.update({p.name: p.stop() for p in tail})
        return codes
