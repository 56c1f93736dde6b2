"""The output folder of an acceptance run: new or empty, or emptied on request, and the run's
alone while it runs.

A folder that already holds files would lend them to the evidence: the manifest would list
them as if the run had made them. So a folder that is not empty is refused, before anything
in it changes, unless the caller asks for it to be cleared (`rlrws-hil accept --force`). The
folder is locked for the whole run with the run folders' lock (`hil.writeup.run_folder`:
`run.lock`, an exclusive `flock`), so a second `accept` into it is refused at once.
"""

from __future__ import annotations

import shutil
from pathlib import Path

from hil.acceptance.manifest import shown
from hil.writeup.run_folder import LOCK_FILE, RunFolderInUse, RunFolderLock, claim_run_folder

SHOWN_ENTRIES = 3
"""How many of a refused folder's entries its error names."""


class OutFolderError(ValueError):
    """The output folder cannot take an acceptance run: not a folder, not empty, in use."""


def _held_entries(folder: Path) -> list[Path]:
    return sorted(p for p in folder.iterdir() if p.name != LOCK_FILE)


def _clear(entries: list[Path]) -> None:
    for path in entries:
        if path.is_dir() and not path.is_symlink():
            shutil.rmtree(path)
        else:
            path.unlink()


def claim_out_folder(folder: Path, *, force: bool) -> RunFolderLock:
    """Create or lock `folder` for an acceptance run and see that it holds nothing (but its
    lock); `force`: remove what it holds. OutFolderError, with the folder as it was, if it is
    not a folder, another run holds it, or it is not empty and not `force`; the folder is then
    as it was (but for a clearing that failed part way, which the error says)."""
    if folder.exists() and not folder.is_dir():
        raise OutFolderError(f"--out {folder}: not a folder")
    had_lock = (folder / LOCK_FILE).exists()
    try:
        lock = claim_run_folder(folder)
    except RunFolderInUse as exc:
        raise OutFolderError(f"--out {exc}") from None
    try:
        entries = _held_entries(folder)
        if entries and not force:
            names = ", ".join(shown(p.name) for p in entries[:SHOWN_ENTRIES])
            more = ", ..." if len(entries) > SHOWN_ENTRIES else ""
            raise OutFolderError(
                f"--out {folder} is not empty ({len(entries)} entries: {names}{more}); "
                "give a new or empty folder, or --force to clear it"
            )
        try:
            _clear(entries)
        except OSError as exc:
            raise OutFolderError(f"--out {folder}: cannot clear it: {exc}") from None
    except BaseException:
        lock.release()
        if not had_lock:
            (folder / LOCK_FILE).unlink(missing_ok=True)
        raise
    return lock
