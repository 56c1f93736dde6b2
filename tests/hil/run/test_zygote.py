"""Warm starts (`hil.run.zygote`): a process forked by a zygote is what `Popen` would give the
rig (its child, its own session, exactly the environment, its exit code and OS state) and
dies with the rig."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from typing import Any

import pytest
from support.zygote_mains import BURN_CPU_S, PREPARE_BANNER

from hil.run.processes import os_state
from rlrws.bus.coordinator import ProcessState

pytestmark = pytest.mark.processes


@pytest.fixture(scope="module")
def report(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    out = tmp_path_factory.mktemp("zygote")
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)}
    res = subprocess.run(
        [sys.executable, "-m", "support.zygote_mains", str(out)],
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert res.returncode == -signal.SIGKILL, res.stderr
    assert PREPARE_BANNER not in res.stdout  # the zygote's preparation printed to nobody
    return json.loads((out / "report.json").read_text())  # type: ignore[no-any-return]


def test_a_warm_process_runs_main_as_a_rig_child_in_its_own_session(report) -> None:  # type: ignore[no-untyped-def]
    assert report["echo_code"] == 3
    seen = report["echo"]
    assert seen["argv"] == ["echo", "--flag"] and seen["sys_argv"] == ["prog", "echo", "--flag"]
    assert seen["env"] == "echo"  # the rig's environment for it, not the zygote's
    assert seen["parent_env"] is None  # die-with-parent armed (and the variable removed)
    assert seen["ppid"] == report["rig_pid"] and seen["session_leader"] and seen["sigint"]
    assert seen["cmdline"].split() == ["prog", "echo", "--flag"]  # ps shows what it is
    assert seen["prepared"] == []  # a zygote without `prepare` did nothing before it served


def test_a_warm_process_does_not_run_the_rigs_exit_handlers(report) -> None:  # type: ignore[no-untyped-def]
    """A fork inherits them: a test process's removal of its fork server's folder, say, must
    run in none of the warm processes of a run it starts."""
    assert report["burn_code"] == report["graceful_code"] == 0  # processes that exited by main
    assert report["rig_exit_handler_ran_in"] == []


def test_a_zygotes_preparation_is_done_once_before_it_serves(report) -> None:  # type: ignore[no-untyped-def]
    assert report["prepared_code"] == 3 and report["prepared"] == ["warm"]


def test_signals_exit_codes_and_os_state_are_popens(report) -> None:  # type: ignore[no-untyped-def]
    assert report["graceful_code"] == 0
    assert report["stopped_state"] == ProcessState.STOPPED.value
    assert report["killed_code"] == -signal.SIGKILL
    assert report["exited_state"] == ProcessState.EXITED.value


def test_a_reaped_warm_process_says_what_cpu_it_used(report) -> None:  # type: ignore[no-untyped-def]
    """What the run's CPU bench sums (`hil.campaign.run_cpu`): the process's own, from wait4."""
    assert report["burn_code"] == 0
    assert BURN_CPU_S <= report["burn_cpu_s"] < 5.0


def test_a_module_that_does_not_import_is_exit_code_1_with_the_reason(report) -> None:  # type: ignore[no-untyped-def]
    assert report["missing_code"] == 1
    assert "No module named 'no_such_module_here'" in report["missing_log"]


def test_no_zygote_is_forked_from_a_process_running_threads(report) -> None:  # type: ignore[no-untyped-def]
    assert "single-threaded" in report["threaded"] and "2 threads" in report["threaded"]


def test_no_zygote_is_forked_from_a_process_that_opened_a_zenoh_session(report) -> None:  # type: ignore[no-untyped-def]
    """Its runtime's threads outlive the session, and a fork would have none of them."""
    assert "before the process opens a Zenoh session" in report["zenoh"]
    assert "net-0" in report["zenoh"] or "rx-0" in report["zenoh"]


def test_a_warm_process_dies_with_the_rig(report) -> None:  # type: ignore[no-untyped-def]
    deadline = time.monotonic() + 10
    while os_state(report["orphan_pid"]) is ProcessState.RUNNING:
        assert time.monotonic() < deadline, "the orphan outlived its rig"
        time.sleep(0.05)


def test_importing_zenoh_starts_no_thread() -> None:
    """What makes a process that imported zenoh safe to fork (its runtime starts when a Zenoh
    session is opened, which only the forked processes do)."""
    code = "import os, zenoh; print(len(os.listdir('/proc/self/task')))"
    res = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=60, check=True
    )
    assert res.stdout.strip() == "1"
