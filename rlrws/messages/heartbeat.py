"""A node's heartbeat on `P/node/<name>/status`: its state, whether it is ready, its counters.

Every node publishes one each `heartbeat_period_s` and whenever its state changes; the
coordinator, the rig's CPU placement and any monitor read them (`Node.watch_status`). Only
`name` and `state` are required: a node that does not say whether it is ready counts as ready.
"""

from __future__ import annotations

from typing import Any, Literal

import msgspec

from rlrws.messages.base import BusMessage, Finite

NodeState = Literal["starting", "ok", "degraded", "stopping"]


class Heartbeat(BusMessage, frozen=True, kw_only=True):
    """`t_s` is the node's clock, `wall_unix_s` the machine's; `reason` says why a node is
    `degraded` (None: it does not say); `waiting_for` lists the lockstep inputs
    (`publisher/key have/need`) the node is still waiting for."""

    name: str
    state: NodeState
    reason: str | None = None
    ready: bool = True
    t_s: Finite | None = None
    wall_unix_s: Finite | None = None
    counters: dict[str, Any] = msgspec.field(default_factory=dict)
    waiting_for: list[str] = msgspec.field(default_factory=list)
