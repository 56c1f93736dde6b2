"""A run's private temporary folder (its credentials' home) that names its owner, and the sweep
of those whose owner is gone.

The rig removes its folder on every way out it can act on (the run's end, an exception,
SIGTERM/SIGINT, which `rlrws-hil` turns into KeyboardInterrupt, and at interpreter exit). A
rig killed by SIGKILL cannot: its folder stays in the temporary directory. So each folder
holds an `owner` file with the process that made it (its pid, its start time, which tells a
reused pid apart, and the boot and pid namespace the pid is of), and the next run's start
removes every folder of this user whose owner has died (`sweep_stale`). A folder with no
owner file (one being made, or of an older version) is never swept, nor one whose owner runs
or is of another boot or container.
"""

from __future__ import annotations

import os
import shutil
import tempfile
from pathlib import Path

PREFIX = "rlrws-run-"
OWNER_FILE = "owner"
_GONE = frozenset("ZX")  # /proc/PID/stat: zombie, dead
_STARTTIME_FIELD = 19  # field 22 of /proc/PID/stat, counted from the state (field 3)


def _started(pid: int) -> str | None:
    """When process `pid` started (clock ticks after boot, /proc/PID/stat), None if there is
    no such live process."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text(encoding="ascii", errors="replace")
    except OSError:
        return None
    fields = stat[stat.rfind(")") + 2 :].split()  # the name may hold ')' and spaces
    if len(fields) <= _STARTTIME_FIELD or fields[0] in _GONE:
        return None
    return fields[_STARTTIME_FIELD]


def _here() -> str:
    """Which process table a pid is of: this boot and this pid namespace (a folder made in
    another container or before a reboot, in a shared temporary directory, is not judged)."""
    try:
        boot = Path("/proc/sys/kernel/random/boot_id").read_text(encoding="ascii").strip()
        return f"{boot}/{os.readlink('/proc/self/ns/pid')}"
    except OSError:
        return "unknown"


def _owner_record() -> str:
    pid = os.getpid()
    return f"{pid} {_started(pid)} {_here()}\n"


def make_private_dir() -> Path:
    """A new folder in the temporary directory, mode 0700, with this process as its owner."""
    root = Path(tempfile.mkdtemp(prefix=PREFIX))
    try:
        (root / OWNER_FILE).write_text(_owner_record(), encoding="ascii")
    except BaseException:
        shutil.rmtree(root, ignore_errors=True)
        raise
    return root


def _owner_gone(root: Path) -> bool:
    """Whether the owner `root` names has died (False when that cannot be told: no owner
    file, not readable, of another process table)."""
    try:
        pid, started, where = (root / OWNER_FILE).read_text(encoding="ascii").split()
        owner = int(pid)
    except (OSError, ValueError):
        return False
    return where == _here() != "unknown" and _started(owner) != started


def sweep_stale(tmp: Path | None = None) -> list[Path]:
    """Remove this user's run folders in `tmp` (default: the temporary directory) whose owner
    has died; returns those removed."""
    tmp = Path(tmp or tempfile.gettempdir())
    uid = os.getuid()
    swept = []
    for root in sorted(tmp.glob(PREFIX + "*")):
        try:
            mine = root.is_dir() and not root.is_symlink() and root.stat().st_uid == uid
        except OSError:
            continue
        if mine and _owner_gone(root):
            shutil.rmtree(root, ignore_errors=True)
            swept.append(root)
    return swept
