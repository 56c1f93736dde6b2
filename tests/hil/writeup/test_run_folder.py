"""Run folders: one run at a time, a run.json at every end, a partial trajectory named so."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest
import tomli_w

import hil.writeup.run_report
from hil.run.rig import run_scenario
from hil.scenarios import load_scenario
from hil.scenarios.loader import BUILTIN_DIR
from hil.writeup.run_folder import (
    LOCK_FILE,
    PARTIAL_TRAJECTORY_FILE,
    RUN_FILE,
    TRAJECTORY_FILE,
    RunFolderInUse,
    claim_run_folder,
    complete_trajectory,
    discard_write_up,
    is_unfinished,
    unfinished_runs,
    write_run_json,
)
from rlrws.common.toml_text import loads_toml


def test_a_held_folder_is_refused_naming_it_and_the_holder(tmp_path: Path) -> None:
    lock = claim_run_folder(tmp_path / "run")
    with pytest.raises(RunFolderInUse, match=rf"{tmp_path / 'run'} is in use .*pid {os.getpid()}"):
        claim_run_folder(tmp_path / "run")
    lock.release()
    lock.release()  # idempotent
    claim_run_folder(tmp_path / "run").release()


@pytest.mark.processes
def test_the_lock_of_a_killed_run_does_not_block_the_next(tmp_path: Path) -> None:
    holder = textwrap.dedent(
        f"""
        import sys, time
        from pathlib import Path
        from hil.writeup.run_folder import claim_run_folder
        lock = claim_run_folder(Path({str(tmp_path)!r}))
        print("held", flush=True)
        time.sleep(120)
        """
    )
    proc = subprocess.Popen([sys.executable, "-c", holder], stdout=subprocess.PIPE, text=True)
    try:
        assert proc.stdout is not None and proc.stdout.readline().strip() == "held"
        with pytest.raises(RunFolderInUse, match=f"pid {proc.pid}"):
            claim_run_folder(tmp_path)
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait(10)
    assert (tmp_path / LOCK_FILE).exists()  # left behind, and no obstacle
    claim_run_folder(tmp_path).release()


def test_an_unfinished_run_keeps_its_trajectory_as_partial_and_no_write_up(
    tmp_path: Path,
) -> None:
    for name in (TRAJECTORY_FILE, "metrics.json", "figure.png"):
        (tmp_path / name).write_text("x")
    (tmp_path / "shadow" / "baseline").mkdir(parents=True)
    discard_write_up(tmp_path)
    assert sorted(p.name for p in tmp_path.iterdir()) == [PARTIAL_TRAJECTORY_FILE]
    write_run_json(tmp_path, "error", "a reason", scenario="s")
    body = json.loads((tmp_path / RUN_FILE).read_text())
    assert (body["status"], body["reason"], body["scenario"]) == ("error", "a reason", "s")
    assert body["files"] == [{"name": PARTIAL_TRAJECTORY_FILE, "size_bytes": 1}]


def test_a_trajectory_is_partial_until_the_run_completes_it(tmp_path: Path) -> None:
    (tmp_path / PARTIAL_TRAJECTORY_FILE).write_text("t_s\n")
    complete_trajectory(tmp_path)
    assert sorted(p.name for p in tmp_path.iterdir()) == [TRAJECTORY_FILE]
    assert (tmp_path / TRAJECTORY_FILE).read_text() == "t_s\n"


def test_a_folder_a_run_started_in_and_did_not_end_in_is_unfinished(tmp_path: Path) -> None:
    ended, killed, running, other = (tmp_path / n for n in ("ended", "killed", "running", "x"))
    for folder in (ended, killed):
        claim_run_folder(folder).release()
    write_run_json(ended, "passed", "ok")
    held = claim_run_folder(running)  # a live run: not unfinished, only not finished yet
    other.mkdir()  # never a run's folder
    try:
        assert unfinished_runs(tmp_path) == [killed]
        assert is_unfinished(killed) and not is_unfinished(running) and not is_unfinished(other)
    finally:
        held.release()
    assert unfinished_runs(tmp_path) == [killed, running]
    assert unfinished_runs(killed) == [killed] and unfinished_runs(tmp_path / "none") == []


def test_a_seed_sumo_would_refuse_is_refused_before_the_folder_is_touched(
    tmp_path: Path,
) -> None:
    with pytest.raises(ValueError, match="seed must be 0 <= seed < 2"):
        run_scenario(
            load_scenario("single-red"),
            warner="none",
            driver=None,
            mode="lockstep",
            seed=2**63,
            out_dir=tmp_path / "run",
        )
    assert not (tmp_path / "run").exists()


@pytest.mark.processes
@pytest.mark.parametrize(
    ("exc", "reason"),
    [
        (RuntimeError("write-up broke"), "the rig raised: RuntimeError('write-up broke')"),
        (KeyboardInterrupt(), "interrupted"),  # Ctrl-C, or SIGTERM to rlrws-hil
    ],
)
def test_a_run_the_rig_raises_in_says_error_and_releases_its_folder(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, exc: BaseException, reason: str
) -> None:
    """SUMO alone (warner none): the write-up raises after the loop has run."""

    def broken(*_args: object, **_kwargs: object) -> None:
        raise exc

    # the rig imports the write-up when the loop has run (not before its first grant)
    monkeypatch.setattr(hil.writeup.run_report, "finish_run", broken)
    scenario = load_scenario("single-red").model_copy(update={"duration_s": 3.0})
    (tmp_path / "metrics.json").write_text("{}")  # an earlier run's
    with pytest.raises(type(exc)):
        run_scenario(
            scenario, warner="none", driver=None, mode="lockstep", seed=None, out_dir=tmp_path
        )
    body = json.loads((tmp_path / RUN_FILE).read_text())
    assert body["status"] == "error"
    assert body["reason"] == reason
    names = {f["name"] for f in body["files"]}
    assert PARTIAL_TRAJECTORY_FILE in names and TRAJECTORY_FILE not in names
    assert "metrics.json" not in names and not (tmp_path / "metrics.json").exists()
    assert len((tmp_path / PARTIAL_TRAJECTORY_FILE).read_text().splitlines()) > 10
    claim_run_folder(tmp_path).release()  # released on the way out


SHORT_RED_S = 20.0
"""The first run's simulated (and, realtime, wall) time: the ego is still approaching the red,
well before the bar, so of single-red's checks those on the approach apply."""


def short_single_red(folder: Path) -> Path:
    """single-red cut to `SHORT_RED_S`, with the checks that hold on the approach alone (no
    violation, no collision), as a scenario file."""
    data = loads_toml((BUILTIN_DIR / "single-red.toml").read_text(encoding="utf-8"))
    data["duration_s"] = SHORT_RED_S
    data["acceptance"] = [
        c for c in data["acceptance"] if c["metric"] in ("red_light_violation", "collision")
    ]
    path = folder / "short-red.toml"
    path.write_text(tomli_w.dumps(data), encoding="utf-8")
    return path


@pytest.mark.hil
def test_a_second_run_on_the_same_out_is_refused_at_once(tmp_path: Path) -> None:
    """Two `rlrws-hil run` with one --out: the second exits at once naming the first's pid,
    and the first runs to the end untouched. The first runs in realtime, so it lasts its 20 s
    on the wall clock: the second is refused while it runs however loaded the machine is."""
    script = Path(sys.executable).with_name("rlrws-hil")
    argv = [str(script)] if script.exists() else [sys.executable, "-m", "hil.cli.main"]
    out = tmp_path / "run"
    scenario = str(short_single_red(tmp_path))
    cmd = [*argv, "run", scenario, "--out", str(out), "--shared-cpus", "--no-unaided"]
    first = subprocess.Popen(
        [*cmd, "--mode", "realtime"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    try:
        deadline = time.monotonic() + 60
        while not (out / "config").exists():  # the first holds the folder and has started
            assert first.poll() is None and time.monotonic() < deadline, first.communicate()
            time.sleep(0.05)
        second = subprocess.run(cmd, capture_output=True, text=True, timeout=60, check=False)
        refused_while_the_first_ran = first.poll() is None  # it did not wait for the folder
        stdout, stderr = first.communicate(timeout=300)
    finally:
        if first.poll() is None:
            first.kill()
    assert second.returncode == 1
    assert f"RunFolderInUse: {out} is in use by another run (pid {first.pid})" in second.stderr
    assert refused_while_the_first_ran
    assert first.returncode == 0, stderr
    body = json.loads((out / RUN_FILE).read_text())
    assert body["status"] == "passed", body["reason"]
    assert {"metrics.json", TRAJECTORY_FILE, "recording.mcap"} <= {f["name"] for f in body["files"]}
    assert json.loads((out / "metrics.json").read_text())["duration_s"] >= SHORT_RED_S - 0.2
    # `rlrws-hil run` forks the run's processes from a zygote that did their imports
    assert json.loads((out / "timing.json").read_text())["cpu_placement"]["warm_start"] is True


@pytest.mark.processes
def test_a_run_that_ran_but_failed_its_checks_says_failed_naming_them(tmp_path: Path) -> None:
    """SUMO alone (warner none), 3 s: the ego cannot have stopped before the bar yet."""
    scenario = load_scenario("single-red").model_copy(update={"duration_s": 3.0})
    (tmp_path / PARTIAL_TRAJECTORY_FILE).write_text("x")  # an earlier run's
    res = run_scenario(
        scenario, warner="none", driver=None, mode="lockstep", seed=None, out_dir=tmp_path
    )
    assert res.ok and not res.metrics["acceptance"]["passed"]
    failed = [c["name"] for c in res.metrics["acceptance"]["checks"] if not c["passed"]]
    body = json.loads((tmp_path / RUN_FILE).read_text())
    assert body["status"] == "failed"
    assert body["reason"] == f"acceptance failed: {', '.join(failed)}"
    assert (body["scenario"], body["warner"], body["seed"]) == ("single-red", "none", 1)
    names = [f["name"] for f in body["files"]]
    assert names == sorted(names) and {TRAJECTORY_FILE, "metrics.json"} <= set(names)
    assert PARTIAL_TRAJECTORY_FILE not in names
    sizes = {f["name"]: f["size_bytes"] for f in body["files"]}
    assert sizes["metrics.json"] == (tmp_path / "metrics.json").stat().st_size
