"""A killed rig, through real processes: `rlrws-hil run` killed mid-run (its main process
only, as the OOM killer or `kill -9` would) leaves no process of its run behind, a folder
that says it is unfinished, and credentials the next run sweeps; the next run in the folder
says it found an unfinished run and completes it. Stopped by SIGTERM or SIGINT, it stops its
processes, removes its credentials and says in `run.json` that it was interrupted."""

from __future__ import annotations

import contextlib
import json
import os
import signal
import subprocess
import time
from pathlib import Path

import psutil
import pytest

from hil.run.private_dir import PREFIX
from hil.run.processes import entry_point
from hil.writeup.run_folder import PARTIAL_TRAJECTORY_FILE, RUN_FILE, TRAJECTORY_FILE

pytestmark = [pytest.mark.hil, pytest.mark.timeout(420)]
CHILDREN = {
    "rlrws.bus.hub": "hub",
    "rlrws-warner": "rlrws-warner",
    "rsu-sim": "rsu-sim",
    "obu-sim": "obu-sim",
    "rlrws-record": "recorder",
}
"""A child of the rig by what its command line holds (SUMO is libsumo, in the rig itself)."""
CHILD_EXIT_S = 60.0
"""How long the rig and its children may take to see the signal or their parent gone and
close (a bound, not a measurement): the recorder closes its recording first, which took over
20 s on two cores busy with another suite."""


def _name(proc: psutil.Process) -> str:
    try:
        line = " ".join(proc.cmdline())
    except psutil.Error:
        return "(gone)"
    return next((name for part, name in CHILDREN.items() if part in line), line)


def _rig_argv(out: Path, mode: str = "lockstep") -> list[str]:
    return [*entry_point("rlrws-hil", "hil.cli.main"), "run", "single-red", "--out", str(out),
            "--no-unaided", "--mode", mode]  # fmt: skip


def _wait_running(rig: subprocess.Popen[bytes], partial: Path, log: Path) -> None:
    """Until the closed loop has written steps (every process is up), or fail with the log."""
    deadline = time.monotonic() + 180
    while time.monotonic() < deadline:
        if partial.exists() and partial.read_text().count("\n") > 50:
            return
        if rig.poll() is not None:
            pytest.fail(f"the rig ended before it was killed:\n{log.read_text()}")
        time.sleep(0.2)
    pytest.fail(f"{partial} never grew:\n{log.read_text()}")


def _default_sigint() -> None:
    """SIGINT as a terminal delivers it: a test run in the background (a shell's `&`, as CI
    may start it) inherits SIGINT ignored, and so would the rig."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _start_and_signal(
    tmp_path: Path, sig: signal.Signals, mode: str = "lockstep"
) -> tuple[Path, Path, dict[str, str], int | None]:
    """`rlrws-hil run` of single-red in `tmp_path/run`, sent `sig` (its main process alone)
    once the closed loop runs; its children checked gone. Returns the folder, the runs'
    temporary directory, their environment and the rig's exit code (None: it did not exit)."""
    tmp = tmp_path / "tmp"  # the runs' temporary directory: their credentials, and only theirs
    tmp.mkdir()
    env = {**os.environ, "TMPDIR": str(tmp)}
    out = tmp_path / "run"
    log = tmp_path / "rig.log"
    with log.open("wb") as stream:
        rig = subprocess.Popen(
            _rig_argv(out, mode),
            stdout=stream,
            stderr=subprocess.STDOUT,
            env=env,
            preexec_fn=_default_sigint,
        )
    code: int | None = None
    try:
        _wait_running(rig, out / PARTIAL_TRAJECTORY_FILE, log)
        children = psutil.Process(rig.pid).children(recursive=True)
        assert {_name(c) for c in children} >= set(CHILDREN.values())
        assert len(list(tmp.glob(PREFIX + "*"))) == 1  # the run's credentials
        rig.send_signal(sig)  # its children are in sessions of their own: they get nothing
        code = rig.wait(CHILD_EXIT_S)
    finally:
        if rig.poll() is None:
            rig.kill()
            rig.wait()
    _gone, alive = psutil.wait_procs(children, timeout=CHILD_EXIT_S)
    left = sorted(_name(p) for p in alive)
    for proc in alive:  # nor does a failing test leave them
        with contextlib.suppress(psutil.Error):
            proc.kill()
    assert not left, f"left running: {left}"
    return out, tmp, env, code


def test_a_sigkilled_rig_leaves_nothing_running_and_its_folder_says_it_is_unfinished(
    tmp_path: Path,
) -> None:
    out, tmp, env, _code = _start_and_signal(tmp_path, signal.SIGKILL)
    assert (out / PARTIAL_TRAJECTORY_FILE).exists()
    assert not (out / TRAJECTORY_FILE).exists() and not (out / RUN_FILE).exists()
    partial = (out / PARTIAL_TRAJECTORY_FILE).read_bytes()

    again = subprocess.run(_rig_argv(out), capture_output=True, text=True, env=env, timeout=300)
    assert again.returncode == 0, again.stdout + again.stderr
    assert f"unfinished run in {out} (no run.json): cleared, this run replaces it" in again.stdout
    assert not list(tmp.glob(PREFIX + "*"))  # the killed run's swept, the next run's removed
    assert json.loads((out / RUN_FILE).read_text())["status"] == "passed"
    assert not (out / PARTIAL_TRAJECTORY_FILE).exists()
    assert (out / TRAJECTORY_FILE).read_bytes().startswith(partial)  # lockstep: the same run


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
def test_a_terminated_rig_stops_its_processes_removes_its_credentials_and_says_so(
    tmp_path: Path, sig: signal.Signals
) -> None:
    # in realtime the run lasts its 60 s on the wall clock, so the signal comes in mid-run
    # (a lockstep run can reach its end before a loaded machine has sent it)
    out, tmp, _env, code = _start_and_signal(tmp_path, sig, mode="realtime")
    assert code == 130  # rlrws-hil: interrupted
    assert not list(tmp.glob(PREFIX + "*"))
    body = json.loads((out / RUN_FILE).read_text())
    assert (body["status"], body["reason"]) == ("error", "interrupted")
    assert (out / PARTIAL_TRAJECTORY_FILE).exists() and not (out / TRAJECTORY_FILE).exists()
