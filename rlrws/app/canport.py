"""Where the warner's vehicle CAN comes from and its cluster frame goes to.

On the rig (and whenever the vehicle network is the bus) CAN is the key `P/can/<channel>`,
subscribed through the node so that lockstep counts the frames. In a vehicle it is any
python-can interface (`socketcan` on `vcan0` or a real adapter), polled from a node timer so
every handler still runs in the node's one thread. The warner's logic sees `can.Message`s
either way.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Protocol

import can
from pydantic import ConfigDict, Field

from rlrws.bus import Backlog, Envelope, LinkSettings, Node, keys
from rlrws.bus.can_zenoh import CanFrameError, can_message_from_payload, encode_can_frame
from rlrws.common.settings_file import StrictNumbers


class CanSettings(StrictNumbers):
    """`interface` None: the bus key `can/<channel>`; else a python-can interface name
    (realtime only: a real bus runs on the wall clock)."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    interface: str | None = None
    channel: str = "vehicle"
    poll_period_s: float = Field(0.005, gt=0, description="python-can interfaces only")
    max_frames_per_poll: int = Field(
        64,
        ge=1,
        description="python-can interfaces only: frames read in one poll, the rest left to the "
        "interface's queue (a flood never takes the warner's thread); 64 per 5 ms is 12,800 "
        "frames/s, three times what a 500 kbit/s vehicle bus carries (about 4,000 8-byte "
        "frames/s; a judgement)",
    )


class CanPort(Protocol):
    def send(self, msg: can.Message, now_s: float) -> None: ...
    def close(self) -> None: ...


OnFrame = Callable[[can.Message, float], None]
OnError = Callable[[str], None]


class BusKeyPort:
    """CAN as the bus key `can/<channel>`, through the node (counted by lockstep). `link`
    None: listen only (a shadow warner sends no frame, and declares no publisher, so lockstep
    sees no path from it to the vehicle CAN)."""

    def __init__(
        self,
        node: Node,
        settings: CanSettings,
        link: LinkSettings | None,
        on_frame: OnFrame,
        on_error: OnError,
        backlog: Backlog | None = None,
    ) -> None:
        key = keys.can(settings.channel)
        self._pub = node.publisher(key, link) if link is not None else None

        def on_sample(payload: bytes, meta: Envelope) -> None:
            try:
                msg = can_message_from_payload(payload, meta)
            except CanFrameError as exc:
                on_error(str(exc))
                return
            on_frame(msg, meta.arrived_s if meta.arrived_s is not None else node.clock.now_s())

        # frames only update the shell; realtime, `backlog` bounds those waiting for it
        node.subscribe(key, on_sample, sends=False, backlog=backlog)

    def send(self, msg: can.Message, now_s: float) -> None:
        if self._pub is None:
            raise can.CanOperationError("this port listens only")
        self._pub.put(encode_can_frame(msg), created_s=now_s)

    def close(self) -> None:
        """The node closes the publisher and the subscription."""


class PythonCanPort:
    """CAN on a python-can interface, read on a node timer (at most `max_frames_per_poll`
    frames a poll)."""

    def __init__(self, node: Node, settings: CanSettings, on_frame: OnFrame) -> None:
        self._bus = can.Bus(interface=settings.interface, channel=settings.channel)
        self._on_frame = on_frame
        self._max_frames = settings.max_frames_per_poll
        node.timer(settings.poll_period_s, self.poll, sends=False)

    def poll(self, now_s: float) -> None:
        """Hand on the frames waiting, at most `max_frames_per_poll` (the node's timer)."""
        for _ in range(self._max_frames):
            msg = self._bus.recv(0.0)
            if msg is None:
                return
            self._on_frame(msg, now_s)

    def send(self, msg: can.Message, now_s: float) -> None:
        self._bus.send(msg)

    def close(self) -> None:
        self._bus.shutdown()
