"""The rig's intersection geometry -> the J2735 MAP the RSU broadcasts (built once)."""

from __future__ import annotations

import json
from pathlib import Path

from pydantic import ValidationError

from rlrws.j2735 import MapData
from rlrws.j2735.geometry import LaneSpec, build_intersection_map
from rsu_sim.truth import WorldGeometry


class GeometryError(ValueError):
    """The geometry file is missing, not JSON, or not a WorldGeometry."""


def load_geometry_file(path: Path) -> WorldGeometry:
    """Read the `python -m hil.world geometry` JSON; every problem names the file."""
    try:
        raw = json.loads(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise GeometryError(f"{path}: cannot read geometry: {exc.strerror or exc}") from exc
    except json.JSONDecodeError as exc:
        raise GeometryError(f"{path}: not valid JSON: {exc}") from exc
    try:
        return WorldGeometry.model_validate(raw)
    except ValidationError as exc:
        raise GeometryError(f"{path}: not an intersection geometry: {exc}") from exc


def build_map(geometry: WorldGeometry) -> MapData:
    """Ingress lanes from the stop bar outwards with their (egress lane, signal group) links."""
    lanes = [
        LaneSpec(
            lane_id=lane.map_lane_id,
            ingress=True,
            approach_id=lane.approach_id,
            nodes_latlon=list(lane.nodes_latlon),
            connects_to=[(link.egress_map_lane_id, link.signal_group) for link in lane.links],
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
