"""`rsu-sim --config FILE`: the roadside unit process.

Reads the controller truth on `P/truth/signal` (another intersection's RSU: on its
`truth_key`), broadcasts SPaT every `spat_period_s` and the MAP every `map_period_s` on
`P/v2x/air` through the `air` link, as J2735 UPER MessageFrames (with `signing`: inside
IEEE 1609.2 SignedData); with `udp_forward = "HOST:PORT"` also as one UDP datagram each, as
an RSU forwards them to a real OBU or a warner on another machine (realtime).
"""

from __future__ import annotations

import logging
import socket
from collections.abc import Sequence
from typing import NoReturn

from rlrws.bus import Envelope, Node, keys
from rlrws.bus.process import nothing_to_close, process_main
from rlrws.bus.process_exit import exit_after
from rlrws.common.udp import parse_udp_address
from rlrws.dot2.pki import PkiError
from rlrws.messages.geometry import GeometryError, load_geometry_file
from rsu_sim.rsu import Rsu
from rsu_sim.settings import RsuSettings

log = logging.getLogger("rsu_sim")


class UdpForward:
    """An unconnected UDP socket sending each frame to one address (a lost datagram is
    counted, never fatal: the air link is lossy too)."""

    def __init__(self, address: str) -> None:
        host, port = parse_udp_address(address)
        self._to = (host, port)
        self._sock = socket.socket(
            socket.AF_INET6 if ":" in host else socket.AF_INET, socket.SOCK_DGRAM
        )
        self.errors = 0

    def send(self, frame: bytes) -> None:
        try:
            self._sock.sendto(frame, self._to)
        except OSError:
            self.errors += 1


def build(settings: RsuSettings) -> Node:
    """The RSU node, wired and not started. GeometryError if the geometry file is bad,
    PkiError if the signing certificate or key is."""
    geometry = load_geometry_file(settings.geometry_file)
    signer = settings.signing.signer() if settings.signing is not None else None
    node = Node(settings.node)
    rsu = Rsu(settings, geometry, node.clock.utc_at, signer)
    air = node.publisher(keys.V2X_AIR, settings.air)
    forward = UdpForward(settings.udp_forward) if settings.udp_forward else None

    def broadcast(frame: bytes, now_s: float) -> None:
        air.put(frame, created_s=now_s)
        if forward is not None:
            forward.send(frame)

    log.info("intersection %d, run %s", rsu.intersection_id, settings.node.bus.run_id)

    def on_truth(payload: bytes, _meta: Envelope) -> None:
        rsu.on_truth(payload, node.clock.now_s())

    def on_spat(now_s: float) -> None:
        frame = rsu.spat_frame(now_s)
        if frame is not None:
            broadcast(frame, now_s)

    def on_map(now_s: float) -> None:
        frame = rsu.map_frame(now_s)
        if frame is not None:
            broadcast(frame, now_s)
            rsu.counters["map.sent"] += 1
        node.status("ok" if rsu.truth_fresh(now_s) else "degraded", **rsu.counters)

    node.subscribe(settings.truth_key, on_truth, sends=False)  # SPaT goes out on its timer
    node.timer(settings.spat_period_s, on_spat)
    node.timer(settings.map_period_s, on_map)
    return node


def main(argv: Sequence[str] | None = None) -> int:
    return process_main(
        argv,
        RsuSettings,
        "rsu-sim",
        __doc__.splitlines()[0],
        lambda settings: (build(settings), nothing_to_close),
        (GeometryError, ConnectionError, PkiError),
    )


def cli() -> NoReturn:
    """The `rsu-sim` console script: `main`, then a quick exit (see `process_exit`)."""
    exit_after(main)


if __name__ == "__main__":
    cli()
