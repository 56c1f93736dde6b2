"""A run's Zenoh hub and its credentials.

Every run has a hub of its own (`python -m rlrws.bus.hub`) on a free loopback port, holding
the run's fresh credentials and the access control derived from the participant table
(`hil.run.participants.access_policy`). The credentials are written into a private directory
outside the run folder (the configs name the files; `hil.run.private_dir`) and removed when
the run ends, however it ends where the rig can act, also at interpreter exit; the folders of
rigs that could not (SIGKILL) are swept when the next run writes its own.
"""

from __future__ import annotations

import atexit
import shutil
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from hil.run.participants import Driver, Participant, access_policy
from hil.run.private_dir import make_private_dir, sweep_stale
from hil.run.processes import Launcher, ManagedProcess, WarmStart
from rlrws.bus.access import HUB, HUB_MODULE, write_run_credentials
from rlrws.bus.hub import refusals


@dataclass(frozen=True, slots=True)
class RunCredentials:
    """The run's credentials: each process's `<name>.json` in `dir`, a private directory of
    its own (`root`), removed with `remove` (and at interpreter exit if it was not)."""

    root: Path
    files: dict[str, Path]

    @property
    def dir(self) -> Path:
        return self.root / "credentials"

    @classmethod
    def write(
        cls,
        table: Sequence[Participant],
        run_id: str,
        driver: Driver | None = None,
        can_readers: Sequence[str] = (),
    ) -> RunCredentials:
        """Fresh credentials for a run of `table` driven by `driver` (default: the rig), the
        hub's with the run's access control, and for python-can tools that read the vehicle
        CAN (`can_readers`); first the folders of killed runs are swept
        (`hil.run.private_dir.sweep_stale`)."""
        sweep_stale()
        root = make_private_dir()
        try:
            policy = access_policy(table, run_id, driver=driver, can_readers=can_readers)
            files = write_run_credentials(policy, root / "credentials")
        except BaseException:
            shutil.rmtree(root, ignore_errors=True)
            raise
        credentials = cls(root, files)
        atexit.register(credentials.remove)
        return credentials

    def remove(self) -> None:
        atexit.unregister(self.remove)
        shutil.rmtree(self.root, ignore_errors=True)


def hub_process(
    run_id: str,
    port: int,
    credentials: RunCredentials,
    log_dir: Path,
    launcher: Launcher | None,
) -> ManagedProcess:
    """The run's hub, not yet started (warm with a launcher: `hil.run.zygote`)."""
    hub_args = ["--run-id", run_id, "--port", str(port), "--access", str(credentials.files[HUB])]
    return ManagedProcess(
        HUB,
        [sys.executable, "-m", HUB_MODULE, *hub_args],
        log_dir / f"{HUB}.log",
        warm=WarmStart(HUB_MODULE, (HUB_MODULE, *hub_args)),
        launcher=launcher,
    )


def hub_refusals(hub: ManagedProcess) -> dict[str, int]:
    """What the hub's log says it refused (its access-control decisions are not logged in a
    rig run: a line per message, `python -m rlrws.bus.hub --log-denials`)."""
    try:
        text = hub.log_path.read_text(encoding="utf-8", errors="replace")
    except OSError:
        return {}
    return {"auth_failed": refusals(text.splitlines())["auth_failed"]}
