"""A run's folder: one run at a time in it, and a `run.json` that says how the run ended.

Two runs writing into one folder would read each other's configs and join each other's bus,
so `claim_run_folder` takes an exclusive `flock` on `run.lock` for the whole run and refuses a
folder another run holds, at once, naming the holder's pid. The kernel drops the lock with
the process that held it: a run that was killed leaves no lock behind that blocks the next.

`run.json` is written at every end of a run the rig can act on, also when it raised: `status`
is `passed` (it ran and its acceptance passed), `failed` (it ran, its acceptance failed) or
`error` (it did not run to the end), with the reason and every file the folder holds, with its
size. The trajectory is written as `trajectory.partial.csv` while the run runs and renamed to
`trajectory.csv` once it has run to the end (`complete_trajectory`), so a run that did not,
also one killed before it could say so, keeps what it had under a name that says it is
partial, and no write-up.

A folder a run started in (`run.lock`) that holds no `run.json` and no live run is a run that
was killed before it could write one (`unfinished_runs`): the commands that meet such a folder
say so and what they do about it (`say_unfinished`).
"""

from __future__ import annotations

import fcntl
import json
import os
import shutil
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

from rich.console import Console

RUN_SCHEMA = "rlrws-hil/run/1"
RUN_FILE = "run.json"
LOCK_FILE = "run.lock"
TRAJECTORY_FILE = "trajectory.csv"
RUN_FIGURE = "figure.png"
RUN_REPORT = "report.html"
PLAYER_FILE = "player.json"
PARTIAL_TRAJECTORY_FILE = "trajectory.partial.csv"
SHADOW_DIR = "shadow"
"""The run folder's sub-folder of the shadow warners, one folder each."""
WRITE_UP = (
    "metrics.json",
    "warnings.csv",
    "timing.json",
    RUN_FIGURE,
    RUN_REPORT,
    PLAYER_FILE,
    "pacing.json",
)
"""What `hil.writeup.run_report.finish_run` (and realtime pacing) adds to a run's folder, with
the shadow warners' folder: removed again when the run then turns out not to have run to the
end (a process exited with an error), so a run that did not end has no metrics."""
EARLIER_RUN = (*WRITE_UP, TRAJECTORY_FILE, PARTIAL_TRAJECTORY_FILE, RUN_FILE)
"""What an earlier run in the same folder left that this run writes anew or not at all:
removed when the run starts, so the folder holds only this run's results."""

Status = Literal["passed", "failed", "error"]


class RunFolderInUse(RuntimeError):
    """Another live run holds the folder's lock."""


@dataclass
class RunFolderLock:
    """The held lock of a run folder; `release` it (idempotent) when the run has ended."""

    folder: Path
    fd: int | None

    def release(self) -> None:
        if self.fd is not None:
            fcntl.flock(self.fd, fcntl.LOCK_UN)
            os.close(self.fd)
            self.fd = None


def claim_run_folder(folder: Path) -> RunFolderLock:
    """Create `folder` if needed and lock it for this process, or raise RunFolderInUse."""
    folder.mkdir(parents=True, exist_ok=True)
    fd = os.open(folder / LOCK_FILE, os.O_RDWR | os.O_CREAT, 0o600)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        holder = os.read(fd, 32).decode(errors="replace").strip()
        os.close(fd)
        who = f" (pid {holder})" if holder.isdigit() else ""
        raise RunFolderInUse(f"{folder} is in use by another run{who}") from None
    except BaseException:
        os.close(fd)
        raise
    os.ftruncate(fd, 0)
    os.write(fd, f"{os.getpid()}\n".encode())
    return RunFolderLock(folder, fd)


def clear_earlier_run(folder: Path) -> None:
    """Remove what an earlier run in `folder` left of its results (`EARLIER_RUN`)."""
    for name in EARLIER_RUN:
        (folder / name).unlink(missing_ok=True)
    shutil.rmtree(folder / SHADOW_DIR, ignore_errors=True)


def complete_trajectory(folder: Path) -> None:
    """A run that ran to the end: its `trajectory.partial.csv` renamed (atomically) to
    `trajectory.csv`."""
    (folder / PARTIAL_TRAJECTORY_FILE).replace(folder / TRAJECTORY_FILE)


def discard_write_up(folder: Path) -> None:
    """A run that did not run to the end: no write-up, its trajectory named as partial (also
    when it was completed and the run then failed to say how it ended)."""
    for name in WRITE_UP:
        (folder / name).unlink(missing_ok=True)
    shutil.rmtree(folder / SHADOW_DIR, ignore_errors=True)
    trajectory = folder / TRAJECTORY_FILE
    if trajectory.exists():
        trajectory.replace(folder / PARTIAL_TRAJECTORY_FILE)


def _held(lock: Path) -> bool:
    """Whether a live process holds the run lock `lock` (a flock: dropped with its holder)."""
    try:
        fd = os.open(lock, os.O_RDONLY)
    except OSError:
        return False
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        return True
    finally:
        os.close(fd)  # closing the descriptor drops a lock taken here
    return False


def is_unfinished(folder: Path) -> bool:
    """Whether a run started in `folder` (`run.lock`) that no run ended in (no `run.json`) nor
    still runs in (the lock is free): a run killed before it could say how it ended."""
    lock = folder / LOCK_FILE
    return lock.is_file() and not (folder / RUN_FILE).exists() and not _held(lock)


def unfinished_runs(root: Path) -> list[Path]:
    """The unfinished runs' folders in `root`, itself included (`is_unfinished`), sorted."""
    if not root.is_dir():
        return []
    return sorted(lock.parent for lock in root.rglob(LOCK_FILE) if is_unfinished(lock.parent))


def say_unfinished(
    console: Console, folders: Iterable[Path], action: Callable[[Path], str]
) -> None:
    """What a command says of each unfinished run's folder it meets: what it found and
    `action(folder)`, what it does about it."""
    for folder in folders:
        note = f"unfinished run in {folder} (no {RUN_FILE}): {action(folder)}"
        console.print(note, style="yellow", markup=False, highlight=False, soft_wrap=True)


def folder_files(folder: Path) -> list[dict[str, Any]]:
    """Every file under `folder` but the lock and run.json, by path relative to it, sorted."""
    skip = {LOCK_FILE, RUN_FILE}
    return [
        {"name": path.relative_to(folder).as_posix(), "size_bytes": path.stat().st_size}
        for path in sorted(folder.rglob("*"))
        if path.is_file() and path.relative_to(folder).as_posix() not in skip
    ]


def write_run_json(folder: Path, status: Status, reason: str, **identity: Any) -> Path:
    """Write `run.json` with the status, the reason, the run's identity and its files."""
    body = {
        "schema": RUN_SCHEMA,
        "status": status,
        "reason": reason,
        **identity,
        "files": folder_files(folder),
    }
    path = folder / RUN_FILE
    part = path.with_name(RUN_FILE + ".part")
    part.write_text(json.dumps(body, indent=1, sort_keys=True) + "\n", encoding="utf-8")
    part.replace(path)
    return path
