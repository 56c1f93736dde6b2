"""The rig's intersection geometry -> the J2735 MAP the RSU broadcasts (built once)."""

from __future__ import annotations

from rlrws.j2735 import MapData
from rlrws.j2735.geometry import LaneSpec, build_intersection_map
from rlrws.messages.geometry import WorldGeometry


def build_map(geometry: WorldGeometry) -> MapData:
    """Ingress lanes from the stop bar outwards with their (egress lane, signal group) links."""
    lanes = [
        LaneSpec(
            lane_id=lane.map_lane_id,
            ingress=True,
            approach_id=lane.approach_id,
            nodes_latlon=list(lane.nodes_latlon),
            connects_to=lane.connects_to,
            lane_width_m=lane.width_m,
        )
        for lane in geometry.ingress
    ]
    lanes += [
        LaneSpec(
            lane_id=lane.map_lane_id,
            ingress=False,
            approach_id=lane.approach_id,
            nodes_latlon=list(lane.nodes_latlon),
            lane_width_m=lane.width_m,
        )
        for lane in geometry.egress
    ]
    return build_intersection_map(
        geometry.intersection_id, geometry.ref_lat_deg, geometry.ref_lon_deg, lanes
    )
