"""The world geometry file: the intersection's lanes in latitude / longitude.

The rig writes it (`python -m hil.world geometry`, and beside each run's configs) from the
built SUMO network; the RSU builds its J2735 MAP from it and the OBU takes the RSU's position
from it. SUMO ids are kept alongside the MAP lane ids. Ingress polylines start at the stop bar
and run upstream (J2735 order); egress polylines start at the junction and run away from it.
"""

from __future__ import annotations

import json
from pathlib import Path

from pydantic import Field, ValidationError

from rlrws.messages.base import Message

LatLon = tuple[float, float]


class GeometryError(ValueError):
    """The geometry file is missing, not JSON, or not a WorldGeometry."""


class LaneLink(Message):
    """One movement from an ingress lane: where it goes and which signal group governs it."""

    egress_lane_id: str
    egress_map_lane_id: int = Field(ge=0, le=255)
    signal_group: int = Field(ge=1, le=255)
    link_index: int = Field(ge=0)
    direction: str = Field(description='SUMO dir: "s" through, "r" right, "l" left')


class IngressLane(Message):
    """An approach lane ending at a stop bar. `nodes_latlon[0]` is the stop bar centre."""

    lane_id: str
    map_lane_id: int = Field(ge=0, le=255)
    leg: str
    approach_id: int = Field(ge=0, le=15)
    signal_group: int = Field(ge=1, le=255)
    length_m: float = Field(gt=0)
    width_m: float = Field(gt=0)
    nodes_latlon: tuple[LatLon, ...] = Field(min_length=2)
    links: tuple[LaneLink, ...]

    @property
    def connects_to(self) -> list[tuple[int, int]]:
        """(egress MAP lane id, signal group) pairs, the shape `LaneSpec.connects_to` takes."""
        return [(link.egress_map_lane_id, link.signal_group) for link in self.links]


class EgressLane(Message):
    """A lane leaving the junction; `nodes_latlon[0]` is at the junction edge."""

    lane_id: str
    map_lane_id: int = Field(ge=0, le=255)
    leg: str
    approach_id: int = Field(ge=0, le=15)
    width_m: float = Field(gt=0)
    nodes_latlon: tuple[LatLon, ...] = Field(min_length=2)


class WorldGeometry(Message):
    """Everything a MAP builder needs: the intersection, its reference point and its lanes."""

    net_file: str
    intersection_id: int = Field(ge=0, le=65535)
    ref_lat_deg: float = Field(ge=-90, le=90)
    ref_lon_deg: float = Field(ge=-180, le=180)
    tls_id: str
    ingress: tuple[IngressLane, ...] = Field(min_length=1)
    egress: tuple[EgressLane, ...] = ()

    def ingress_lane(self, lane_id: str) -> IngressLane:
        for lane in self.ingress:
            if lane.lane_id == lane_id:
                return lane
        raise KeyError(f"no ingress lane {lane_id!r}; known: {[x.lane_id for x in self.ingress]}")

    def to_json_dict(self) -> dict[str, object]:
        """The file's JSON object."""
        return self.model_dump(mode="json")


def load_geometry_file(path: Path) -> WorldGeometry:
    """Read a geometry file; every problem names the file."""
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
