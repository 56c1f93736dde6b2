"""`obu-sim --config FILE`: the on-board unit and the ego's vehicle network.

Reads the vehicle truth on `P/truth/vehicles`; emits the ego's GNSS fix as its BSM on
`P/obu/gnss`, VEHICLE_DYNAMICS (50 Hz) and RADAR_LEAD (20 Hz, only with a lead within radar
range) on `P/can/<channel>`, relays what it hears on `P/v2x/air` to `P/obu/v2x` while within
V2X range of the RSU, and puts the connected vehicles' BSMs on `P/obu/v2x` (with `signing`:
inside IEEE 1609.2 SignedData).
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from typing import NoReturn

import can

from obu_sim.obu import Obu
from obu_sim.settings import ObuSettings
from rlrws.bus import Envelope, Node, keys
from rlrws.bus.can_zenoh import encode_can_frame
from rlrws.bus.process import nothing_to_close, process_main
from rlrws.bus.process_exit import exit_after
from rlrws.dot2.pki import PkiError
from rlrws.messages.geometry import GeometryError, load_geometry_file

log = logging.getLogger("obu_sim")
STATUS_PERIOD_S = 1.0


def rsu_position(settings: ObuSettings) -> tuple[float, float]:
    """The RSU's (lat, lon): given explicitly, else the intersection's reference point."""
    if settings.rsu_lat_deg is not None and settings.rsu_lon_deg is not None:
        return settings.rsu_lat_deg, settings.rsu_lon_deg
    if settings.geometry_file is None:
        raise GeometryError("no RSU position: give geometry_file or rsu_lat_deg/rsu_lon_deg")
    geometry = load_geometry_file(settings.geometry_file)
    return geometry.ref_lat_deg, geometry.ref_lon_deg


def build(settings: ObuSettings) -> Node:
    """The OBU node, wired and not started. GeometryError if the geometry file is bad,
    PkiError if the signing certificate or key is."""
    rsu_lat, rsu_lon = rsu_position(settings)
    signer = settings.signing.signer() if settings.signing is not None else None
    node = Node(settings.node)
    obu = Obu(settings, rsu_lat, rsu_lon, node.clock.utc_at, signer)
    gnss = node.publisher(keys.OBU_GNSS, settings.gnss)
    v2x = node.publisher(keys.OBU_V2X, settings.v2x)
    bus = node.publisher(keys.can(settings.can_channel), settings.can)

    def put_can(msg: can.Message | None, now_s: float) -> None:
        if msg is not None:
            bus.put(encode_can_frame(msg), created_s=now_s)

    def on_truth(payload: bytes, _meta: Envelope) -> None:
        obu.on_truth(payload, node.clock.now_s())

    def on_air(payload: bytes, _meta: Envelope) -> None:
        now_s = node.clock.now_s()
        if obu.relays(now_s):
            v2x.put(payload, created_s=now_s)

    def on_gnss(now_s: float) -> None:
        frame = obu.gnss_frame(now_s)
        if frame is not None:
            gnss.put(frame, created_s=now_s)

    def on_bsm(now_s: float) -> None:
        for frame in obu.connected_frames(now_s):
            v2x.put(frame, created_s=now_s)

    def on_status(now_s: float) -> None:
        node.status("ok" if obu.live(now_s) else "degraded", **obu.counters)

    node.subscribe(keys.TRUTH_VEHICLES, on_truth, sends=False)
    node.subscribe(keys.V2X_AIR, on_air)
    node.timer(settings.gnss_period_s, on_gnss)
    node.timer(settings.bsm_period_s, on_bsm)
    node.timer(settings.can_period_s, lambda now_s: put_can(obu.dynamics_frame(now_s), now_s))
    node.timer(settings.radar_period_s, lambda now_s: put_can(obu.radar_frame(now_s), now_s))
    node.timer(STATUS_PERIOD_S, on_status)
    return node


def main(argv: Sequence[str] | None = None) -> int:
    return process_main(
        argv,
        ObuSettings,
        "obu-sim",
        __doc__.splitlines()[0],
        lambda settings: (build(settings), nothing_to_close),
        (GeometryError, ConnectionError, PkiError),
        lambda settings: f"ego {settings.ego_id}, run {settings.node.bus.run_id}",
    )


def cli() -> NoReturn:
    """The `obu-sim` console script: `main`, then a quick exit (see `process_exit`)."""
    exit_after(main)


if __name__ == "__main__":
    cli()
