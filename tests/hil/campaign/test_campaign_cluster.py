"""A campaign on a cluster started by hand (`dask scheduler`, `dask worker`) and a campaign
stopped with Ctrl-C: both as real processes on loopback, with short runs of single-red."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import psutil
import pytest

from hil.campaign.store import read_results
from rlrws.bus.config import free_port

pytestmark = pytest.mark.hil
CLI = [sys.executable, "-m", "hil.cli.main", "campaign"]
SHORT = """
name = "short"
scenarios = ["single-red"]
keep_recording = false
[factors]
duration_s = [15.0]
seed = {seeds}
"""


def _file(tmp_path: Path, seeds: list[int]) -> Path:
    path = tmp_path / "short.toml"
    path.write_text(SHORT.format(seeds=seeds))
    return path


def _stop(proc: subprocess.Popen[bytes]) -> None:
    if proc.poll() is None:
        proc.terminate()
        try:
            proc.wait(timeout=20)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


def test_a_campaign_on_a_scheduler_and_workers_started_by_hand(tmp_path: Path) -> None:
    port = free_port()
    address = f"tcp://127.0.0.1:{port}"
    log = open(tmp_path / "cluster.log", "wb")  # noqa: SIM115
    scheduler = subprocess.Popen(
        [sys.executable, "-m", "distributed.cli.dask_scheduler", "--host", "127.0.0.1",
         "--port", str(port), "--no-dashboard"],
        stdout=log, stderr=log,
    )  # fmt: skip
    worker = subprocess.Popen(
        [sys.executable, "-m", "distributed.cli.dask_worker", address, "--host", "127.0.0.1",
         "--nthreads", "1", "--nworkers", "2", "--no-dashboard",
         "--local-directory", str(tmp_path / "dask")],
        stdout=log, stderr=log,
    )  # fmt: skip
    try:
        out = tmp_path / "out"
        res = subprocess.run(
            [*CLI, str(_file(tmp_path, [1, 2])), "--scheduler", address, "--out", str(out)],
            capture_output=True, text=True, timeout=600, check=False,
        )  # fmt: skip
        assert res.returncode == 0, res.stdout + res.stderr
        assert f"scheduler {address}:" in res.stdout and "dashboard" not in res.stdout
        rows, _ = read_results(out / "results.parquet")
        assert sorted(r["seed"] for r in rows) == [1, 2]
        assert all(r["status"] in ("passed", "failed") for r in rows)
        assert all(str(r["worker"]).startswith("tcp://127.0.0.1:") for r in rows)
        assert all((Path(r["run_dir"]) / "metrics.json").is_file() for r in rows)
    finally:
        _stop(worker)
        _stop(scheduler)
        log.close()


def _left(sid: int, folder: Path) -> list[psutil.Process]:
    """The campaign's processes still running: its session (client, cluster, fork servers,
    the runs' rigs) and the runs' children, which have sessions of their own and a config file
    in the folder on their command line. A zombie has ended (as `hil.run.processes` counts
    it): one whose parent is gone waits for the machine's init to reap it, on init's time (the
    client's multiprocessing resource tracker ends so, after the client)."""
    out = []
    for proc in psutil.process_iter():
        try:
            if proc.status() == psutil.STATUS_ZOMBIE:
                continue
            if os.getsid(proc.pid) == sid or str(folder) in " ".join(proc.cmdline()):
                out.append(proc)
        except (ProcessLookupError, PermissionError, psutil.Error):
            continue
    return out


def _interruptible() -> None:
    """SIGINT as a terminal's foreground job has it: a shell without job control starts its
    background commands (a CI step run with `&`) with SIGINT ignored, and Python then never
    turns it into KeyboardInterrupt."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def test_ctrl_c_stops_cleanly_and_keeps_what_finished(tmp_path: Path) -> None:
    out = tmp_path / "out"
    # Ctrl-C as the first row is stored: the two workers' first points are done by then, the
    # next two have just started (a warm run takes seconds), so it comes before the last
    seeds = list(range(1, 5))
    path = _file(tmp_path, seeds)
    proc = subprocess.Popen(
        [*CLI, str(path), "--workers", "2", "--out", str(out)],
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, start_new_session=True,
        preexec_fn=_interruptible,
    )  # fmt: skip
    try:
        deadline = time.monotonic() + 400
        while not list((out / "parts").glob("*.parquet")) and time.monotonic() < deadline:
            assert proc.poll() is None, proc.stdout.read().decode()  # type: ignore[union-attr]
            time.sleep(0.2)
        os.killpg(proc.pid, signal.SIGINT)  # what a terminal's Ctrl-C does
        output = proc.communicate(timeout=120)[0].decode()
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    assert proc.returncode == 130, output
    assert "interrupted" in output
    # the workers ignore it (the campaign closes them): none dies under its nanny or loses
    # its scheduler, each with its traceback
    assert "Dask Worker process" not in output and "distributed.worker" not in output
    rows, meta = read_results(out / "results.parquet")
    assert meta["interrupted"] == "true"
    page = (out / "report.html").read_text(encoding="utf-8")
    assert "INTERRUPTED" in page and f"--out {out} --resume" in page
    finished = [r for r in rows if r["status"] != "error"]
    assert 1 <= len(finished) < len(seeds)
    assert all((Path(r["run_dir"]) / "metrics.json").is_file() for r in finished)
    deadline = time.monotonic() + 30
    while _left(proc.pid, out) and time.monotonic() < deadline:
        time.sleep(0.5)
    assert not _left(proc.pid, out), "processes of the campaign are left"
    # and --resume runs what had not finished
    res = subprocess.run(
        [*CLI, str(path), "--workers", "2", "--out", str(out), "--resume"],
        capture_output=True, text=True, timeout=600, check=False,
    )  # fmt: skip
    assert res.returncode == 0, res.stdout + res.stderr
    again, _ = read_results(out / "results.parquet")
    assert sorted(r["seed"] for r in again) == seeds
    kept = {r["point_id"]: r["wall_s"] for r in finished}
    assert {r["point_id"]: r["wall_s"] for r in again if r["point_id"] in kept} == kept
