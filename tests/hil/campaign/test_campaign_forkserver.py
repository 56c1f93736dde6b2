"""The fork server: a fresh fork per run; a crashed run retried once, then an error."""

from __future__ import annotations

import os
import sys
from pathlib import Path

import pytest

from hil.campaign import execute
from hil.campaign.points import make_point
from hil.scenarios import load_scenario

pytestmark = pytest.mark.processes
HERE = Path(__file__).resolve().parent


@pytest.fixture
def point():  # type: ignore[no-untyped-def]
    return make_point(
        load_scenario("single-red"), "rlrws", None, {"seed": 3}, mode="lockstep", code="src-t"
    )


@pytest.fixture(autouse=True)
def importable(monkeypatch: pytest.MonkeyPatch) -> None:
    """The forks import this folder's `crashy` module."""
    monkeypatch.setenv("PYTHONPATH", os.pathsep.join([str(HERE), *sys.path]))
    monkeypatch.setattr(execute, "_servers", type(execute._servers)())


def test_each_call_is_a_fresh_fork_of_one_warm_server(tmp_path: Path, point) -> None:  # type: ignore[no-untyped-def]
    first = execute.run_task(point, tmp_path, "src-t", False, "crashy:report_pid")
    second = execute.run_task(point, tmp_path, "src-t", False, "crashy:report_pid")
    assert first["status"] == second["status"] == "passed"
    assert first["pid"] != second["pid"] and first["ppid"] == second["ppid"] != os.getpid()
    assert first["attempts"] == 1
    assert execute._servers.server.threads == 1  # single-threaded: forking it is safe


def test_a_crashed_run_is_retried_once(tmp_path: Path, point) -> None:  # type: ignore[no-untyped-def]
    row = execute.run_task(point, tmp_path, "src-t", False, "crashy:crash_once")
    assert row["status"] == "passed" and row["attempts"] == 2


def test_a_run_that_crashes_twice_is_an_error_with_the_reason(tmp_path: Path, point) -> None:  # type: ignore[no-untyped-def]
    row = execute.run_task(point, tmp_path, "src-t", False, "crashy:always_crash")
    assert row["status"] == "error" and row["attempts"] == 2
    assert row["error"] == (
        "the run's process crashed (killed by signal 11); then "
        "the run's process crashed (killed by signal 11)"
    )
    assert row["point_id"] == point.point_id and "rlrws-hil run" in row["repro"]
