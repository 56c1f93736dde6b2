"""How much input the warner holds: the backlogs of its bus keys and the vehicles it tracks.

A flood (a replayed SPaT at 10 kHz, BSMs of thousands of made-up vehicles) must cost a
bounded amount of memory and time, and must never leave the warner deciding on a backlog of
old messages. What it drops is counted, and the warning says `degraded` (reason `overload`)
for every cycle in which it had to drop something it could not replace by a newer copy.
"""

from __future__ import annotations

from collections.abc import Hashable, Mapping

from pydantic import ConfigDict, Field

from rlrws.app.intersections import IntersectionSettings
from rlrws.bus import Backlog, Drops
from rlrws.common.settings_file import StrictNumbers
from rlrws.dot2.secured import peek_frame
from rlrws.j2735.frame import peek_message_id
from rlrws.j2735.peek import peek_intersection
from rlrws.j2735.schema import MESSAGE_TYPES

_LATEST_WINS = frozenset(i for i, name in MESSAGE_TYPES.items() if name in ("SPAT", "MapData"))


def v2x_slot(payload: bytes) -> Hashable | None:
    """SPaT and MAP: the latest of each message type and intersection wins (two RSUs' SPaTs
    waiting at once are both handled); BSMs queue. A SPaT or MAP whose intersection cannot
    be peeked (cut short) is the latest of its type alone. Signed frames are slotted by the
    frame inside their envelope."""
    message_id = peek_message_id(payload)
    if message_id not in _LATEST_WINS:
        return None
    return message_id, peek_intersection(peek_frame(payload))


def _the_fix(_payload: bytes) -> str:
    """Every ego fix is the latest of one slot."""
    return "fix"


class InputSettings(StrictNumbers):
    """Bounds of the warner's inputs (realtime backlogs; the tracked vehicles in both modes)."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    v2x_backlog: int = Field(
        128,
        ge=2,
        description="V2X frames waiting to be handled (SPaT and MAP: latest wins per intersection)",
    )
    can_backlog: int = Field(128, ge=1, description="vehicle CAN frames waiting to be handled")
    max_connected: int = Field(
        64, ge=1, description="connected vehicles tracked at once: the nearest to the ego"
    )
    max_replaced_per_cycle: int = Field(
        50, ge=0, description="latest-wins replacements in one warning cycle before overload"
    )
    intersections: IntersectionSettings = IntersectionSettings()

    def v2x(self) -> Backlog:
        return Backlog(self.v2x_backlog, v2x_slot)

    @staticmethod
    def gnss() -> Backlog:
        """The ego's fix: only the newest counts, an older one waiting is simply replaced."""
        return Backlog(1, _the_fix)

    def can(self) -> Backlog:
        return Backlog(self.can_backlog)


class BacklogLosses:
    """Turns the node's drop counts into what the warning cycle in which they grew lost.

    A message pushed out of a full backlog is lost: any is an overload. One replaced by a
    newer copy of itself (latest wins) loses nothing, and happens now and then when the
    warner is a little late; more than `max_replaced` in one cycle is a flood."""

    def __init__(self, max_replaced: int) -> None:
        self._max_replaced = max_replaced
        self._last: dict[str, Drops] = {}

    def lost(self, dropped: Mapping[str, Drops]) -> str | None:
        """What was dropped since the last call, or None if it was nothing to speak of."""
        why = self.peek(dropped)
        self._last = dict(dropped)
        return why

    def peek(self, dropped: Mapping[str, Drops]) -> str | None:
        """What `lost` would say now, without ending the cycle (a prediction's look)."""
        parts = []
        for key, now in sorted(dropped.items()):
            last = self._last.get(key, Drops())
            overflowed, replaced = now.overflowed - last.overflowed, now.replaced - last.replaced
            if overflowed > 0:
                parts.append(f"{overflowed} lost on {key}")
            if replaced > self._max_replaced:
                parts.append(f"{replaced} replaced by newer on {key}")
        return ", ".join(parts) if parts else None
