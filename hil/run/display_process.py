"""The browser display as a process of a run (`rlrws-hil run --display`): its settings and its
entry in the run's table.

The display (`rlrws-display`, `hil.display`) is an observer: outside the lockstep barrier, it
never holds the run up, and the rig waits for it before t = 0 and stops it last, as the
recorder. Its rights on the bus are read-only: it subscribes to the keys it shows and
publishes nothing but what every node may (its heartbeat, lockstep ack and liveliness token;
`rlrws.bus.access`). The rig starts it as `rlrws-display --config FILE` from these settings,
so the rig never imports the display.
"""

from __future__ import annotations

from typing import Any

from pydantic import ConfigDict, Field, field_validator, model_validator

from hil.run.participants import Participant, RunContext
from rlrws.bus import keys
from rlrws.bus.node import NodeSettings
from rlrws.common.settings_file import SettingsPath, StrictNumbers

DISPLAY = "display"
"""The display's node, user and process name on a run."""
DISPLAY_SCRIPT = "rlrws-display"
DISPLAY_MODULE = "hil.display.main"
LOOPBACK = "127.0.0.1"
DISPLAY_READS = (
    keys.WARNER_WARNING,
    "shadow/*/warning",
    keys.TRUTH_SIGNAL,
    keys.TRUTH_VEHICLES,
    keys.OBU_V2X,
    keys.NODE_STATUS_ALL,
)
"""What the display shows: the driving and the shadow warnings, SUMO's truth, the SPaTs the
OBU hands on, the nodes' heartbeats (`hil.display.frames` reads exactly these)."""


def check_loopback(host: str) -> str:
    """`host` if it is the loopback address, else ValueError: the display serves this machine
    only (docs/security.md: every socket of the rig is on 127.0.0.1)."""
    if host != LOOPBACK:
        raise ValueError(f"the display binds {LOOPBACK} only, not {host!r}")
    return host


class DisplaySettings(StrictNumbers):
    """The display's settings: where it serves the pages and its source, a run's bus (`node`)
    or a recording (`replay`)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    host: str = Field(LOOPBACK, description="the address served on: 127.0.0.1 only")
    port: int = Field(0, ge=0, le=65535, description="the port served on; 0: a free one")
    node: NodeSettings | None = Field(
        None, description="the display's node on a run's bus (a live run), realtime"
    )
    replay: SettingsPath | None = Field(None, description="a recording (.mcap) to replay instead")
    speed: float = Field(1.0, ge=1.0, le=20.0, description="a replay's starting speed, x1-x20")

    @field_validator("host")
    @classmethod
    def _loopback(cls, host: str) -> str:
        return check_loopback(host)

    @model_validator(mode="after")
    def _one_source(self) -> DisplaySettings:
        if (self.node is None) == (self.replay is None):
            raise ValueError("a display shows either a run's bus (node) or a recording (replay)")
        if self.node is not None and self.node.time_mode != "realtime":
            raise ValueError("the display's node runs on the wall clock (time_mode realtime)")
        return self


def display(port: int) -> Participant:
    """The display as an observer of a run, serving on `port` of 127.0.0.1."""

    def settings(ctx: RunContext) -> dict[str, Any]:
        return {"port": port, "node": ctx.node(DISPLAY, time_mode="realtime")}

    return Participant(
        DISPLAY,
        DISPLAY_SCRIPT,
        DISPLAY_MODULE,
        "observer",
        DisplaySettings,
        settings,
        reads=DISPLAY_READS,
    )
