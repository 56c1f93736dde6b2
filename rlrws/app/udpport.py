"""The warner's V2X input from a real RSU's UDP forward.

Deployed RSUs forward what they broadcast (SPaT, MAP, sometimes BSMs) as UDP datagrams, one
`MessageFrame` each, bare or in IEEE 1609.2. With `v2x_udp.listen = "HOST:PORT"` the warner
binds a UDP socket there (127.0.0.1 unless a field set-up names its interface) and reads it on
a node timer, so every datagram reaches the shell in the node's one thread, as a bus message
does, with its arrival time, and as it was received: the shell's verification
(`WarnerShell.on_v2x`) checks a signed frame's PSID, chain, freshness and novelty exactly as
it checks one from the bus. Realtime only: a real RSU runs on the wall clock.

A flood must not take the node's thread: each poll reads at most `max_datagrams_per_poll`
datagrams and leaves the rest to the kernel's receive buffer, which drops what no longer fits.
The kernel says how many it dropped (`SO_RXQ_OVFL`, Linux): counted as
`v2x_udp.kernel_dropped` and handed to the warning cycle as a loss (`dropped`), so the
warning is `degraded` (`overload: ...`) in a cycle in which datagrams were lost. The kernel
reports its count with the next datagram it queues, so drops show when traffic goes on.
"""

from __future__ import annotations

import logging
import socket
import sys
from collections import Counter
from collections.abc import Callable

from pydantic import ConfigDict, Field, field_validator

from rlrws.bus import Drops, Node
from rlrws.common.settings_file import StrictNumbers
from rlrws.common.udp import MAX_DATAGRAM_BYTES, parse_udp_address

log = logging.getLogger(__name__)

SO_RXQ_OVFL = 40
"""Linux's socket option (asm-generic/socket.h; Python's socket module does not name it):
each datagram comes with the count of datagrams the socket has dropped so far."""
_DROPS_SPACE = socket.CMSG_SPACE(4)  # the option's ancillary data: a 32-bit count


class V2xUdpSettings(StrictNumbers):
    """`listen` None: V2X comes from the bus key `obu/v2x` only."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    listen: str | None = Field(
        None,
        description="HOST:PORT, e.g. 127.0.0.1:47900; another address than loopback takes "
        "unsigned frames only with allow_unsigned_field_port (docs/security.md)",
    )
    poll_period_s: float = Field(0.005, gt=0)
    max_datagrams_per_poll: int = Field(
        64,
        ge=1,
        description="datagrams read in one poll, the rest left to the kernel's buffer: 64 per "
        "5 ms is 12,800/s, a hundred times an RSU's forward (SPaT 10 Hz and MAP 1 Hz per "
        "intersection, BSMs 10 Hz per vehicle), and a poll's work stays a few ms (a judgement)",
    )

    @field_validator("listen")
    @classmethod
    def _address(cls, value: str | None) -> str | None:
        if value is not None:
            parse_udp_address(value)
        return value


class UdpV2xPort:
    """A bound UDP socket read on a node timer; each datagram goes to `on_v2x` as received.

    `counters` (the shell's) count `v2x_udp.received` and `v2x_udp.kernel_dropped`."""

    def __init__(
        self,
        node: Node,
        settings: V2xUdpSettings,
        on_v2x: Callable[[bytes, float], None],
        counters: Counter[str],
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
        try:
            self._sock.setsockopt(socket.SOL_SOCKET, SO_RXQ_OVFL, 1)
        except OSError as exc:  # not Linux: what the kernel drops cannot be counted
            log.warning("v2x_udp %s: kernel drops not counted: %s", settings.listen, exc)
        self._counters = counters
        self.kernel_dropped = 0
        self._loss_key = f"v2x_udp {settings.listen} (kernel receive buffer full)"
        limit = settings.max_datagrams_per_poll

        def poll(now_s: float) -> None:
            for _ in range(limit):
                try:
                    data, ancillary, _flags, _sender = self._sock.recvmsg(
                        MAX_DATAGRAM_BYTES, _DROPS_SPACE
                    )
                except BlockingIOError:
                    return
                counters["v2x_udp.received"] += 1
                self._read_drops(ancillary)
                on_v2x(data, now_s)

        node.timer(settings.poll_period_s, poll, sends=False)

    def _read_drops(self, ancillary: list[tuple[int, int, bytes]]) -> None:
        for level, kind, data in ancillary:
            if level == socket.SOL_SOCKET and kind == SO_RXQ_OVFL and len(data) >= 4:
                dropped = int.from_bytes(data[:4], sys.byteorder)
                if dropped > self.kernel_dropped:  # cumulative since the socket was made
                    self.kernel_dropped = dropped
                    self._counters["v2x_udp.kernel_dropped"] = dropped

    def dropped(self) -> dict[str, Drops]:
        """What the kernel dropped so far, as a bounded subscription's losses (`Node.dropped`)."""
        return {self._loss_key: Drops(overflowed=self.kernel_dropped)}

    @property
    def address(self) -> tuple[str, int]:
        """Where it listens (the port the system gave, for port 0)."""
        return self._sock.getsockname()[:2]

    def close(self) -> None:
        self._sock.close()
