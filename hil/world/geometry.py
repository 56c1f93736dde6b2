"""Lane geometry of the built network in latitude / longitude, for the RSU's J2735 MAP: the
world geometry message (`rlrws.messages.geometry.WorldGeometry`) the rig writes.

Read from the `.net.xml` with sumolib (geo conversion by pyproj from the network's
`<location>`), so the MAP and the GNSS fixes come from the same projection SUMO uses.
Ingress polylines start at the stop bar and run upstream (J2735 order); egress polylines
start at the junction and run away from it. Link indices come from the built network.
"""

from __future__ import annotations

import math
from pathlib import Path

import sumolib

from hil.world.reference import INTERSECTION_ID, LEGS, REF_LAT_DEG, REF_LON_DEG, TLS_ID
from rlrws.j2735.geometry import LocalFrame
from rlrws.messages.geometry import EgressLane, IngressLane, LaneLink, LatLon, WorldGeometry


def _densify(points: list[tuple[float, float]], max_segment_m: float) -> list[tuple[float, float]]:
    """Insert points so no segment is longer than max_segment_m (J2735 node offsets are
    bounded, and a MAP builder should not have to split 990 m segments itself)."""
    out = [points[0]]
    for (x0, y0), (x1, y1) in zip(points, points[1:], strict=False):
        n = max(1, math.ceil(math.hypot(x1 - x0, y1 - y0) / max_segment_m))
        out += [(x0 + (x1 - x0) * k / n, y0 + (y1 - y0) * k / n) for k in range(1, n + 1)]
    return out


def load_geometry(net_file: Path, max_segment_m: float = 100.0) -> WorldGeometry:
    """Read the ingress and egress lanes of the signalised junction from a built network."""
    net = sumolib.net.readNet(str(net_file))

    def latlon(points: list[tuple[float, float]]) -> tuple[LatLon, ...]:
        pts = _densify(points, max_segment_m)
        return tuple((lat, lon) for lon, lat in (net.convertXY2LonLat(x, y) for x, y in pts))

    legs_by_in = {leg.ingress_edge: leg for leg in LEGS.values()}
    # MAP lane ids: ingress lanes 1..8, egress lanes 11..18, in leg order then lane index.
    egress_ids: dict[str, int] = {}
    egress: list[EgressLane] = []
    for n, leg in enumerate(LEGS.values()):
        edge = net.getEdge(leg.egress_edge)
        for lane in edge.getLanes():
            map_id = 11 + 2 * n + lane.getIndex()
            egress_ids[lane.getID()] = map_id
            egress.append(
                EgressLane(
                    lane_id=lane.getID(),
                    map_lane_id=map_id,
                    leg=leg.name,
                    approach_id=leg.approach_id,
                    width_m=lane.getWidth(),
                    nodes_latlon=latlon(list(lane.getShape())),
                )
            )
    links_by_lane: dict[str, list[LaneLink]] = {}
    for in_lane, out_lane, link_index in net.getTLS(TLS_ID).getConnections():
        leg = legs_by_in[in_lane.getEdge().getID()]
        conn = in_lane.getEdge().getConnections(out_lane.getEdge())
        direction = next(c.getDirection() for c in conn if c.getFromLane() is in_lane)
        links_by_lane.setdefault(in_lane.getID(), []).append(
            LaneLink(
                egress_lane_id=out_lane.getID(),
                egress_map_lane_id=egress_ids[out_lane.getID()],
                signal_group=leg.signal_group,
                link_index=link_index,
                direction=direction,
            )
        )
    ingress: list[IngressLane] = []
    for n, leg in enumerate(LEGS.values()):
        for lane in net.getEdge(leg.ingress_edge).getLanes():
            ingress.append(
                IngressLane(
                    lane_id=lane.getID(),
                    map_lane_id=1 + 2 * n + lane.getIndex(),
                    leg=leg.name,
                    approach_id=leg.approach_id,
                    signal_group=leg.signal_group,
                    length_m=lane.getLength(),
                    width_m=lane.getWidth(),
                    nodes_latlon=latlon(list(reversed(lane.getShape()))),
                    links=tuple(sorted(links_by_lane[lane.getID()], key=lambda k: k.link_index)),
                )
            )
    return WorldGeometry(
        net_file=str(net_file),
        intersection_id=INTERSECTION_ID,
        ref_lat_deg=REF_LAT_DEG,
        ref_lon_deg=REF_LON_DEG,
        tls_id=TLS_ID,
        ingress=tuple(ingress),
        egress=tuple(egress),
    )


def moved_geometry(
    geometry: WorldGeometry, east_m: float, north_m: float, intersection_id: int, tls_id: str
) -> WorldGeometry:
    """The same junction `east_m` and `north_m` away, as another intersection (an extra RSU's
    MAP): every position shifted by the degrees that offset is at the reference point (over a
    few km the shape changes by millimetres)."""
    lat, lon = LocalFrame(geometry.ref_lat_deg, geometry.ref_lon_deg).to_latlon(east_m, north_m)
    d_lat, d_lon = lat - geometry.ref_lat_deg, lon - geometry.ref_lon_deg

    def moved(nodes: tuple[LatLon, ...]) -> tuple[LatLon, ...]:
        return tuple((a + d_lat, b + d_lon) for a, b in nodes)

    return geometry.model_copy(
        update={
            "intersection_id": intersection_id,
            "tls_id": tls_id,
            "ref_lat_deg": lat,
            "ref_lon_deg": lon,
            "ingress": tuple(
                g.model_copy(update={"nodes_latlon": moved(g.nodes_latlon)})
                for g in geometry.ingress
            ),
            "egress": tuple(
                g.model_copy(update={"nodes_latlon": moved(g.nodes_latlon)})
                for g in geometry.egress
            ),
        }
    )
