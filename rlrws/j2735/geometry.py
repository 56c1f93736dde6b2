"""MAP geometry: node offsets -> local x/y (m, x east, y north) and latitude/longitude
polylines, ingress lanes with their stop bars, and the rig's MAP builder.

Offsets are placed on the plane tangent to the WGS-84 ellipsoid at the intersection's
reference point (radii of curvature at its latitude). Over the few hundred metres a MAP spans
this is good to well under a centimetre, and it is one linear map, so x/y -> lat/lon -> x/y
is exact up to rounding.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

from rlrws.j2735 import units as u
from rlrws.j2735.messages import (
    ComputedLane,
    Connection,
    GenericLane,
    IntersectionGeometry,
    LaneDirection,
    MapData,
    Node,
    NodeForm,
)

WGS84_A_M = 6_378_137.0
WGS84_E2 = 6.694_379_990_14e-3
#: Lane width assumed where a MAP gives none (J2735 makes laneWidth optional).
DEFAULT_LANE_WIDTH_M = 3.5

XY = tuple[float, float]


@dataclass(frozen=True, slots=True)
class LocalFrame:
    """The tangent plane at a reference point: metres per degree along each axis."""

    ref_lat_deg: float
    ref_lon_deg: float

    @property
    def _m_per_deg(self) -> XY:
        phi = math.radians(self.ref_lat_deg)
        w = 1.0 - WGS84_E2 * math.sin(phi) ** 2
        meridional = WGS84_A_M * (1.0 - WGS84_E2) / w**1.5
        prime_vertical = WGS84_A_M / math.sqrt(w)
        return (math.radians(prime_vertical * math.cos(phi)), math.radians(meridional))

    def to_xy(self, lat_deg: float, lon_deg: float) -> XY:
        mx, my = self._m_per_deg
        return ((lon_deg - self.ref_lon_deg) * mx, (lat_deg - self.ref_lat_deg) * my)

    def to_latlon(self, x_m: float, y_m: float) -> XY:
        mx, my = self._m_per_deg
        return (self.ref_lat_deg + y_m / my, self.ref_lon_deg + x_m / mx)


def frame_of(intersection: IntersectionGeometry) -> LocalFrame:
    if intersection.ref_lat_deg is None or intersection.ref_lon_deg is None:
        raise ValueError(f"intersection {intersection.id} has no reference position")
    return LocalFrame(intersection.ref_lat_deg, intersection.ref_lon_deg)


def lane_xy(intersection: IntersectionGeometry, lane: GenericLane) -> list[XY]:
    """The lane's node positions in the intersection's local frame (first node first)."""
    return _lane_xy(intersection, lane, seen=frozenset())


def _lane_xy(
    intersection: IntersectionGeometry, lane: GenericLane, seen: frozenset[int]
) -> list[XY]:
    if lane.computed is not None:
        return _computed_xy(intersection, lane.computed, seen | {lane.lane_id})
    frame = frame_of(intersection)
    points: list[XY] = []
    x = y = 0.0
    for node in lane.nodes:
        if node.form is NodeForm.LAT_LON:
            if node.lat_deg is None or node.lon_deg is None:
                raise ValueError(f"lane {lane.lane_id}: node-LatLon without a position")
            x, y = frame.to_xy(node.lat_deg, node.lon_deg)
        else:
            x, y = x + node.x_m, y + node.y_m
        points.append((x, y))
    return points


def _computed_xy(
    intersection: IntersectionGeometry, c: ComputedLane, seen: frozenset[int]
) -> list[XY]:
    reference = intersection.lane(c.reference_lane_id)
    if reference is None or c.reference_lane_id in seen:
        raise ValueError(f"computed lane refers to missing or circular lane {c.reference_lane_id}")
    base = _lane_xy(intersection, reference, seen)
    x0, y0 = base[0]
    theta = math.radians(c.rotate_deg or 0.0)  # clockwise, as headings are
    sx, sy = 1.0 + (c.scale_x or 0.0), 1.0 + (c.scale_y or 0.0)
    out: list[XY] = []
    for x, y in base:
        dx, dy = (x - x0) * sx, (y - y0) * sy
        rx = dx * math.cos(theta) + dy * math.sin(theta)
        ry = -dx * math.sin(theta) + dy * math.cos(theta)
        out.append((x0 + c.offset_x_m + rx, y0 + c.offset_y_m + ry))
    return out


def lane_latlon(intersection: IntersectionGeometry, lane: GenericLane) -> list[XY]:
    """The lane's nodes as (lat, lon) degrees."""
    frame = frame_of(intersection)
    return [frame.to_latlon(x, y) for x, y in lane_xy(intersection, lane)]


def lane_widths_m(intersection: IntersectionGeometry, lane: GenericLane) -> list[float]:
    """Width at each node: the intersection's laneWidth plus the running sum of dWidth."""
    width = intersection.lane_width_m or DEFAULT_LANE_WIDTH_M
    nodes = lane.nodes
    if lane.computed is not None:
        reference = intersection.lane(lane.computed.reference_lane_id)
        nodes = reference.nodes if reference is not None else []
    out = []
    for node in nodes:
        width += node.d_width_m or 0.0
        out.append(width)
    return out


@dataclass(frozen=True, slots=True)
class IngressLane:
    """An ingress lane ready for matching: its polyline from the stop bar outwards."""

    intersection_id: int
    lane_id: int
    approach_id: int | None
    points_xy: list[XY]
    widths_m: list[float]
    connections: list[Connection]
    region: int | None = None

    @property
    def stop_bar_xy(self) -> XY:
        return self.points_xy[0]

    @property
    def signal_groups(self) -> tuple[int, ...]:
        """Distinct signal groups of the lane's connections, in MAP order (0, "not
        available", is none)."""
        groups = (c.governing_group for c in self.connections if c.governing_group is not None)
        return tuple(dict.fromkeys(groups))


def ingress_lanes(intersection: IntersectionGeometry) -> list[IngressLane]:
    """The intersection's ingress lanes; ValueError if one cannot be placed."""
    lanes, problems = ingress_lanes_checked(intersection)
    if problems:
        raise ValueError("; ".join(problems))
    return lanes


def ingress_lanes_checked(
    intersection: IntersectionGeometry,
) -> tuple[list[IngressLane], list[str]]:
    """The ingress lanes that can be placed, and why the others cannot (a receiver keeps
    working with the rest of a MAP that has one bad lane)."""
    out: list[IngressLane] = []
    problems: list[str] = []
    for lane in intersection.lanes:
        if not lane.is_ingress:
            continue
        try:
            points = lane_xy(intersection, lane)
        except ValueError as exc:
            problems.append(f"intersection {intersection.id} lane {lane.lane_id}: {exc}")
            continue
        if len(points) < 2:
            problems.append(f"intersection {intersection.id} lane {lane.lane_id}: < 2 nodes")
            continue
        out.append(
            IngressLane(
                intersection_id=intersection.id,
                lane_id=lane.lane_id,
                approach_id=lane.ingress_approach,
                points_xy=points,
                widths_m=lane_widths_m(intersection, lane),  # one per node, as points
                connections=list(lane.connections),
                region=intersection.region,
            )
        )
    return out, problems


# --- the rig's MAP builder --------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class LaneSpec:
    """One lane for `build_intersection_map`. Nodes in (lat, lon) degrees, stop bar first for
    ingress lanes; `connects_to` lists (lane_id, signal_group) pairs."""

    lane_id: int
    ingress: bool
    approach_id: int
    nodes_latlon: list[XY]
    connects_to: list[tuple[int, int]] = field(default_factory=list)
    lane_width_m: float = DEFAULT_LANE_WIDTH_M


def build_intersection_map(
    intersection_id: int,
    ref_lat_deg: float,
    ref_lon_deg: float,
    lanes: Sequence[LaneSpec],
    *,
    revision: int = 0,
    msg_issue_revision: int = 0,
    ref_elev_m: float | None = None,
    name: str | None = None,
) -> MapData:
    """A one-intersection MapData. Each node offset takes the smallest node-XY form that
    holds it (node-LatLon beyond +-327.67 m); the intersection's laneWidth is the first
    lane's width and other lanes differ by a dWidth on their first node."""
    if not lanes:
        raise ValueError("build_intersection_map needs at least one lane")
    frame = LocalFrame(ref_lat_deg, ref_lon_deg)
    base_width_m = lanes[0].lane_width_m
    built = [_built_lane(spec, frame, base_width_m) for spec in lanes]
    geometry = IntersectionGeometry(
        id=intersection_id,
        revision=revision,
        ref_lat_deg=ref_lat_deg,
        ref_lon_deg=ref_lon_deg,
        ref_elev_m=ref_elev_m,
        lane_width_m=base_width_m,
        lanes=built,
        name=name,
    )
    return MapData(intersections=[geometry], msg_issue_revision=msg_issue_revision)


def _built_lane(spec: LaneSpec, frame: LocalFrame, base_width_m: float) -> GenericLane:
    if not 2 <= len(spec.nodes_latlon) <= 63:
        raise ValueError(f"lane {spec.lane_id}: {len(spec.nodes_latlon)} nodes, J2735 needs 2..63")
    nodes: list[Node] = []
    prev_cm = (0, 0)
    d_width = spec.lane_width_m - base_width_m
    for k, (lat, lon) in enumerate(spec.nodes_latlon):
        x, y = frame.to_xy(lat, lon)
        here_cm = (u.node_offset_cm(x, "x"), u.node_offset_cm(y, "y"))
        dx, dy = here_cm[0] - prev_cm[0], here_cm[1] - prev_cm[1]
        form = u.smallest_node_form(dx, dy)
        width = round(d_width, 2) if k == 0 and abs(d_width) >= 0.005 else None
        if form is None:
            q_lat, q_lon = round(lat, 7), round(lon, 7)
            nodes.append(Node(NodeForm.LAT_LON, lat_deg=q_lat, lon_deg=q_lon, d_width_m=width))
            qx, qy = frame.to_xy(q_lat, q_lon)
            prev_cm = (round(qx * 100), round(qy * 100))
        else:
            nodes.append(Node(NodeForm(form), x_m=dx / 100, y_m=dy / 100, d_width_m=width))
            prev_cm = here_cm
    direction = LaneDirection.INGRESS_PATH if spec.ingress else LaneDirection.EGRESS_PATH
    return GenericLane(
        lane_id=spec.lane_id,
        nodes=nodes,
        directional_use=direction,
        ingress_approach=spec.approach_id if spec.ingress else None,
        egress_approach=None if spec.ingress else spec.approach_id,
        connections=[Connection(lane_id=to, signal_group=sg) for to, sg in spec.connects_to],
    )
