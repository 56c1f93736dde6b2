"""The warner's V2X input from a real RSU's UDP forward.

Deployed RSUs forward what they broadcast (SPaT, MAP, sometimes BSMs) as UDP datagrams, one
`MessageFrame` each, bare or in IEEE 1609.2 (`rlrws.j2735.ieee1609`). With
`v2x_udp.listen = "HOST:PORT"` the warner binds a UDP socket there (127.0.0.1 unless a field
set-up names its interface) and drains it on a node timer, so every datagram reaches the
shell in the node's one thread, as a bus message does, with its arrival time. Realtime only:
a real RSU runs on the wall clock.
"""

from __future__ import annotations

import socket
from collections.abc import Callable

from pydantic import BaseModel, ConfigDict, Field, field_validator

from rlrws.bus import Node
from rlrws.common.udp import MAX_DATAGRAM_BYTES, parse_udp_address
from rlrws.j2735.ieee1609 import unwrap_1609dot2


class V2xUdpSettings(BaseModel):
    """`listen` None: V2X comes from the bus key `obu/v2x` only."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    listen: str | None = Field(None, description="HOST:PORT, e.g. 127.0.0.1:47900")
    poll_period_s: float = Field(0.005, gt=0)

    @field_validator("listen")
    @classmethod
    def _address(cls, value: str | None) -> str | None:
        if value is not None:
            parse_udp_address(value)
        return value


class UdpV2xPort:
    """A bound UDP socket drained on a node timer; each datagram's frame goes to `on_v2x`."""

    def __init__(
        self, node: Node, settings: V2xUdpSettings, on_v2x: Callable[[bytes, float], None]
    ) -> None:
        assert settings.listen is not None
        host, port = parse_udp_address(settings.listen)
        family = socket.AF_INET6 if ":" in host else socket.AF_INET
        self._sock = socket.socket(family, socket.SOCK_DGRAM)
        try:
            self._sock.bind((host, port))
        except OSError:
            self._sock.close()
            raise
        self._sock.setblocking(False)
        self.received = 0

        def poll(now_s: float) -> None:
            while True:
                try:
                    data = self._sock.recv(MAX_DATAGRAM_BYTES)
                except BlockingIOError:
                    return
                self.received += 1
                on_v2x(unwrap_1609dot2(data) or data, now_s)

        node.timer(settings.poll_period_s, poll, sends=False)

    @property
    def address(self) -> tuple[str, int]:
        """Where it listens (the port the system gave, for port 0)."""
        return self._sock.getsockname()[:2]

    def close(self) -> None:
        self._sock.close()
