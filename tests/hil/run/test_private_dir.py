"""A run's private temporary folder names its owner; the next run sweeps those whose owner
died (a SIGKILLed rig's credentials) and no other."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from hil.run.hub import RunCredentials
from hil.run.participants import PARTICIPANTS
from hil.run.private_dir import OWNER_FILE, PREFIX, make_private_dir, sweep_stale


@pytest.fixture
def tmp(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """The temporary directory of this test alone (others' runs keep theirs)."""
    monkeypatch.setenv("TMPDIR", str(tmp_path))
    monkeypatch.setattr("tempfile.tempdir", None)  # tempfile reads TMPDIR again
    return tmp_path


def _made_by_a_process_that_exited(tmp: Path) -> Path:
    code = "from hil.run.private_dir import make_private_dir; print(make_private_dir())"
    env = {**os.environ, "TMPDIR": str(tmp)}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env)
    assert out.returncode == 0, out.stderr
    return Path(out.stdout.strip())


@pytest.mark.processes
def test_a_folder_whose_owner_died_is_swept_and_a_live_owners_is_not(tmp: Path) -> None:
    dead = _made_by_a_process_that_exited(tmp)
    mine = make_private_dir()
    assert dead.parent == mine.parent == tmp and dead.name.startswith(PREFIX)
    assert sweep_stale() == [dead]
    assert not dead.exists() and mine.is_dir()


def _rewrite_owner(folder: Path, field: int, value: str) -> None:
    fields = (folder / OWNER_FILE).read_text().split()
    fields[field] = value
    (folder / OWNER_FILE).write_text(" ".join(fields) + "\n")


def test_a_reused_pid_is_not_taken_for_the_owner(tmp: Path) -> None:
    """The owner's pid now names another process (this one): its start time tells them apart."""
    folder = make_private_dir()
    _rewrite_owner(folder, 1, "1")  # the owner started at tick 1, this process later
    assert sweep_stale() == [folder]


@pytest.mark.processes
def test_a_folder_of_another_boot_or_container_is_not_judged(tmp: Path) -> None:
    """Its pid is of another process table: whether that process lives cannot be told here."""
    folder = _made_by_a_process_that_exited(tmp)
    _rewrite_owner(folder, 2, "another-boot/pid:[1]")
    assert sweep_stale() == [] and folder.is_dir()


def test_a_folder_without_an_owner_is_left_as_it_is(tmp: Path) -> None:
    """One being made, or one of an older version, whose owner may still run."""
    older = tmp / f"{PREFIX}older"
    (older / "credentials").mkdir(parents=True)
    assert sweep_stale() == [] and older.is_dir()


@pytest.mark.processes
def test_writing_a_runs_credentials_sweeps_the_dead_and_removing_them_leaves_nothing(
    tmp: Path,
) -> None:
    dead = _made_by_a_process_that_exited(tmp)
    credentials = RunCredentials.write(PARTICIPANTS, "run")
    assert not dead.exists() and credentials.files["hub"].is_file()
    credentials.remove()
    assert list(tmp.iterdir()) == []


@pytest.mark.processes
def test_a_runs_credentials_are_removed_at_interpreter_exit(tmp: Path) -> None:
    """A rig that exits without removing them (an exception past the run, `sys.exit`)."""
    code = (
        "from hil.run.hub import RunCredentials; from hil.run.participants import PARTICIPANTS\n"
        "print(RunCredentials.write(PARTICIPANTS, 'run').root, flush=True)\n"
        "raise SystemExit(3)"
    )
    env = {**os.environ, "TMPDIR": str(tmp)}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env)
    assert out.returncode == 3, out.stderr
    assert Path(out.stdout.strip()).parent == tmp and list(tmp.iterdir()) == []
