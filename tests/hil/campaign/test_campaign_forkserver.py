"""The fork server: a fresh fork per run; a crashed run retried once, then an error."""

from __future__ import annotations

import json
import os
import pickle
import shlex
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from hil.campaign import execute
from hil.campaign.forkserver import ForkPool
from hil.campaign.model import Kept
from hil.campaign.points import make_point
from hil.scenarios import load_scenario

pytestmark = pytest.mark.processes
NO_RECORDING = Kept(recording=False)


@pytest.fixture
def point():  # type: ignore[no-untyped-def]
    return make_point(
        load_scenario("single-red"), "rlrws", None, {"seed": 3}, mode="lockstep", code="src-t"
    )


@pytest.fixture(autouse=True)
def importable(monkeypatch: pytest.MonkeyPatch) -> None:
    """The forks import `support.crashy` (tests/ is on sys.path, pytest's `pythonpath`)."""
    monkeypatch.setenv("PYTHONPATH", os.pathsep.join(sys.path))
    monkeypatch.setattr(execute, "_servers", type(execute._servers)())


def test_each_call_is_a_fresh_fork_of_one_warm_server(tmp_path: Path, point) -> None:  # type: ignore[no-untyped-def]
    first = execute.run_task(point, tmp_path, "src-t", NO_RECORDING, "support.crashy:report_pid")
    second = execute.run_task(point, tmp_path, "src-t", NO_RECORDING, "support.crashy:report_pid")
    assert first["status"] == second["status"] == "passed"
    assert first["pid"] != second["pid"] and first["ppid"] == second["ppid"] != os.getpid()
    assert first["attempts"] == 1
    assert execute._servers.server.threads == 1  # single-threaded: forking it is safe


def test_a_crashed_run_is_retried_once(tmp_path: Path, point) -> None:  # type: ignore[no-untyped-def]
    row = execute.run_task(point, tmp_path, "src-t", NO_RECORDING, "support.crashy:crash_once")
    assert row["status"] == "passed" and row["attempts"] == 2


def test_a_run_that_crashes_twice_is_an_error_with_the_reason(tmp_path: Path, point) -> None:  # type: ignore[no-untyped-def]
    row = execute.run_task(point, tmp_path, "src-t", NO_RECORDING, "support.crashy:always_crash")
    assert row["status"] == "error" and row["attempts"] == 2
    assert row["error"] == (
        "the run's process crashed (killed by signal 11); then "
        "the run's process crashed (killed by signal 11)"
    )
    assert row["point_id"] == point.point_id and "rlrws-hil run" in row["repro"]


@pytest.mark.hil
def test_a_warm_run_gives_a_cold_runs_files_to_the_byte(tmp_path: Path, point) -> None:  # type: ignore[no-untyped-def]
    """The campaign's run (the rig a fork of the warm server, its warner and simulators forks
    of a zygote) and its repro command run cold (`rlrws-hil run --cold-start`, every process
    executed)
    write byte-identical metrics and trajectory."""
    row = execute.run_task(
        point,
        tmp_path,
        "src-t",
        Kept(recording=False, figure=False),
        "support.crashy:run_point_warm_spawns",
    )
    assert row["status"] in ("passed", "failed"), row.get("error")
    modules = sorted(s["module"] for s in row["spawned"])
    # the hub too; no recorder kept
    assert modules == ["obu_sim.main", "rlrws.app.main", "rlrws.bus.hub", "rsu_sim.main"]
    for spawned in row["spawned"]:  # the rig's own child, leading a session of its own
        assert spawned["ppid"] == row["rig_pid"] and spawned["sid"] == spawned["pid"]
    cold = tmp_path / "cold"
    argv = shlex.split(row["repro"])
    res = subprocess.run(
        [sys.executable, "-m", "hil.cli.main", *argv[1:], "--out", str(cold), "--cold-start"],
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    assert res.returncode in (0, 1), res.stderr
    assert not (Path(row["run_dir"]) / "figure.png").exists()  # a campaign run draws none
    assert (cold / "figure.png").is_file()
    assert json.loads((cold / "timing.json").read_text())["cpu_placement"]["warm_start"] is False
    for name in ("metrics.json", "trajectory.csv"):
        assert (cold / name).read_bytes() == (Path(row["run_dir"]) / name).read_bytes(), name


def test_a_pools_workers_each_get_a_fresh_server_forked_from_it(tmp_path: Path, point) -> None:  # type: ignore[no-untyped-def]
    """Two worker threads, one pool: each gets a server of its own, a fork of the pool, and
    each call is a fresh fork of that server."""
    rows: dict[str, list[dict[str, object]]] = {}

    def worker(name: str) -> None:
        rows[name] = [
            execute.run_task(
                point, tmp_path, "src-t", NO_RECORDING, "support.crashy:report_lineage", pool.path
            )
            for _ in range(2)
        ]

    with ForkPool(tmp_path / "pool.log") as pool:
        threads = [threading.Thread(target=worker, args=(n,)) for n in ("a", "b")]
        for t in threads:
            t.start()
        for t in threads:
            t.join(120)
        pool_pid = pool._proc.pid
    servers = {name: {r["ppid"] for r in got} for name, got in rows.items()}
    assert all(len(s) == 1 for s in servers.values()) and servers["a"] != servers["b"]
    assert {r["server_ppid"] for got in rows.values() for r in got} == {pool_pid}
    assert len({r["pid"] for got in rows.values() for r in got}) == 4
    assert not pool.path.exists()  # the pool's socket goes with it


def test_a_pool_server_stops_its_point_when_its_worker_dies(tmp_path: Path, point) -> None:  # type: ignore[no-untyped-def]
    """A worker killed while its point runs: the pool's server stops the point (SIGTERM, as a
    worker's own server's death does), so no orphaned run races the point's retry."""
    with ForkPool(tmp_path / "pool.log") as pool:
        script = (
            "import pickle, sys; from pathlib import Path; from hil.campaign import execute; "
            "p = pickle.loads(Path(sys.argv[1]).read_bytes()); "
            "execute.run_task(p, Path(sys.argv[2]), 'src-t', execute.Kept(recording=False), "
            "'support.crashy:wait_to_be_stopped', Path(sys.argv[3]))"
        )
        (tmp_path / "point.pickle").write_bytes(pickle.dumps(point))
        worker = subprocess.Popen(
            [
                sys.executable,
                "-c",
                script,
                str(tmp_path / "point.pickle"),
                str(tmp_path),
                str(pool.path),
            ]
        )
        try:
            deadline = time.monotonic() + 120
            while not (tmp_path / "started").exists():
                assert worker.poll() is None and time.monotonic() < deadline
                time.sleep(0.05)
            fork = int((tmp_path / "started").read_text())
            worker.kill()
            worker.wait()
            deadline = time.monotonic() + 30
            while Path(f"/proc/{fork}").exists() and time.monotonic() < deadline:
                time.sleep(0.05)
        finally:
            if worker.poll() is None:
                worker.kill()
        assert (tmp_path / "stopped").exists()
        assert not Path(f"/proc/{fork}").exists()
