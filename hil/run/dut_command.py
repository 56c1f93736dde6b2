"""Any command as the device under test: `rlrws-hil run --warner-cmd "CMD ARGS"`.

The command takes the warner's place in the run (`hil.run.participants`): same name
(`rlrws-warner`, the publisher name its warnings carry), same keys, same lockstep role. It
is not one of this project's processes, so it gets no settings file of ours but what any
Zenoh program can use (`docs/protocol.md`, "Running as the device under test"):

- `RLRWS_ZENOH_CONFIG`: a Zenoh config file (JSON5) of the session to open, the one every
  process of the run uses: client of the run's hub on loopback, scouting off. It is written
  readable by this user only: it is where a run's bus credentials go.
- `RLRWS_RUN_ID`, `RLRWS_KEY_PREFIX` (`rlrws/<run_id>`), `RLRWS_NODE_NAME` (the publisher
  name for envelopes, heartbeats, liveliness and acks), `RLRWS_CLOCK` (`lockstep` or
  `realtime`), `RLRWS_UTC_EPOCH` (ISO 8601 UTC of clock time 0), `RLRWS_EPOCH_UNIX_S`
  (realtime: the Unix time of clock time 0), `RLRWS_GEOMETRY_FILE` (the intersection as the
  rig built it, `rlrws.messages.geometry`; a warner in the field has the MAP instead).

The command line is split like a shell would (`shlex`) but never run through one. The
settings recorded for it (`config/rlrws-warner.toml`) are its `node` table; nothing there is
a secret.
"""

from __future__ import annotations

import json
import os
import shlex
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import zenoh
from pydantic import BaseModel, ConfigDict

from hil.run.participants import (
    GEOMETRY_FILE,
    WARNER,
    WARNER_READS,
    Launch,
    Participant,
    RunContext,
)
from rlrws.bus import keys
from rlrws.bus.config import zenoh_config
from rlrws.bus.node import NodeSettings
from rlrws.common.settings_file import StrictNumbers

EXTERNAL = "external"
"""The warner label of a run whose device under test is a command (`run.json`, metrics)."""
ZENOH_CONFIG_FILE = f"{WARNER}.zenoh.json5"
DEFAULT_DUT_TIMEOUT_S = 20.0
"""How long a command DUT may stay silent: to be alive after its start (its liveliness
token), to ack a lockstep grant, or (realtime) between two warnings."""

_CONFIG_PATHS = (
    "mode",
    "scouting/multicast/enabled",
    "scouting/gossip/enabled",
    "scouting/delay",
    "listen/endpoints",
    "connect/endpoints",
    "connect/timeout_ms",
    "connect/exit_on_failure",
    "transport/unicast/lowlatency",
    "transport/unicast/qos/enabled",
    "transport/shared_memory/enabled",
    "transport/auth/usrpwd/user",
    "transport/auth/usrpwd/password",
)
"""What of a session's Zenoh config goes into the DUT's file (read back from the config the
project's own sessions are built with, so both always agree; unset paths are left out)."""


class DutSettings(StrictNumbers):
    """What the rig tells a command DUT, kept as its config record."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    node: NodeSettings


def split_command(command: str) -> list[str]:
    """argv of `--warner-cmd` (shell quoting rules, no shell); ValueError if empty or
    unbalanced."""
    try:
        argv = shlex.split(command)
    except ValueError as err:
        raise ValueError(f"--warner-cmd {command!r}: {err}") from None
    if not argv:
        raise ValueError("--warner-cmd is empty")
    return argv


def zenoh_config_dict(config: zenoh.Config) -> dict[str, Any]:
    """The paths of `_CONFIG_PATHS` that `config` sets, as one nested JSON object."""
    out: dict[str, Any] = {}
    for path in _CONFIG_PATHS:
        try:
            value = json.loads(config.get_json(path))
        except zenoh.ZError:
            continue
        if value is None:
            continue
        *parents, leaf = path.split("/")
        node = out
        for part in parents:
            node = node.setdefault(part, {})
        node[leaf] = value
    return out


def write_private(path: Path, text: str) -> Path:
    """Write `text` to `path`, readable by this user only from the start (0600)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    path.unlink(missing_ok=True)
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
    with os.fdopen(fd, "w", encoding="utf-8") as handle:
        handle.write(text)
    return path


def dut_environment(settings: DutSettings, zenoh_file: Path, geometry_file: Path) -> dict[str, str]:
    """The environment variables a command DUT reads (module docstring)."""
    node = settings.node
    return {
        "RLRWS_ZENOH_CONFIG": str(zenoh_file),
        "RLRWS_RUN_ID": node.bus.run_id,
        "RLRWS_KEY_PREFIX": node.bus.prefix,
        "RLRWS_NODE_NAME": node.name,
        "RLRWS_CLOCK": node.time_mode,
        "RLRWS_UTC_EPOCH": node.utc_epoch.isoformat() if node.utc_epoch else "",
        "RLRWS_EPOCH_UNIX_S": repr(node.epoch_unix_s),
        "RLRWS_GEOMETRY_FILE": str(geometry_file),
    }


def command_launch(argv: list[str]) -> Launch:
    """The `Participant.launch` of a command DUT: writes its Zenoh config file beside the
    configs and returns its argv and environment."""

    def launch(settings: BaseModel, cfg_dir: Path) -> tuple[list[str], dict[str, str]]:
        assert isinstance(settings, DutSettings)
        bus = settings.node.bus
        body = zenoh_config_dict(zenoh_config(bus, bus.load_credentials()))
        zenoh_file = write_private(cfg_dir / ZENOH_CONFIG_FILE, json.dumps(body, indent=1))
        return list(argv), dut_environment(settings, zenoh_file, cfg_dir / GEOMETRY_FILE)

    return launch


def command_warner(command: str) -> Participant:
    """The participant running `command` as the warner under test."""
    argv = split_command(command)

    def settings(ctx: RunContext) -> dict[str, Any]:
        return {"node": ctx.node(WARNER)}

    return Participant(
        WARNER,
        argv[0],
        "",
        "participant",
        DutSettings,
        settings,
        reads=WARNER_READS,
        writes=(keys.WARNER_WARNING,),
        under_test=True,
        launch=command_launch(argv),
    )


def with_command_warner(table: tuple[Participant, ...], command: str) -> tuple[Participant, ...]:
    """`table` with its warner replaced by `command`."""
    dut = command_warner(command)
    return tuple(dut if p.name == WARNER else p for p in table)


class DutSilent(RuntimeError):
    """The command DUT sent nothing for longer than it may (realtime)."""


class DutSilence:
    """Realtime: the run fails once the DUT's warnings stop for `timeout_s` of wall time
    (counted from the first check, the run's t = 0, before its first warning). Lockstep needs
    no watch of its own: a grant nobody acks is the coordinator's `AckTimeoutError`."""

    def __init__(self, name: str, timeout_s: float, clock: Callable[[], float] = time.monotonic):
        self._name = name
        self._timeout_s = timeout_s
        self._clock = clock
        self._count = -1
        self._since = 0.0

    def check(self, warnings_so_far: int) -> None:
        """Call each step with how many warnings have arrived; DutSilent once they stopped."""
        now = self._clock()
        if warnings_so_far != self._count:
            self._count, self._since = warnings_so_far, now
        elif now - self._since > self._timeout_s:
            what = "no warning" if self._count == 0 else f"no warning after its {self._count}th"
            raise DutSilent(f"{self._name}: {what} for {self._timeout_s} s (the DUT is silent)")
