"""MAP geometry and the rig's builder: node forms, offsets back to positions, lane widths."""

from __future__ import annotations

import math

import pytest

from rlrws.j2735.codec import decode_frame, encode_frame
from rlrws.j2735.examples import RIG_REF_LAT_DEG, RIG_REF_LON_DEG, four_leg_lane_specs, four_leg_map
from rlrws.j2735.geometry import (
    LaneSpec,
    LocalFrame,
    build_intersection_map,
    ingress_lanes,
    lane_latlon,
    lane_widths_m,
    lane_xy,
)
from rlrws.j2735.messages import (
    ComputedLane,
    GenericLane,
    IntersectionGeometry,
    LaneDirection,
    MapData,
    Node,
    NodeForm,
)

FRAME = LocalFrame(RIG_REF_LAT_DEG, RIG_REF_LON_DEG)


def latlon(x: float, y: float) -> tuple[float, float]:
    return FRAME.to_latlon(x, y)


def flat(points: list[tuple[float, float]]) -> list[float]:
    return [c for point in points for c in point]


def test_local_frame_round_trip_and_scale() -> None:
    lat, lon = FRAME.to_latlon(100.0, -250.0)
    x, y = FRAME.to_xy(lat, lon)
    assert (x, y) == pytest.approx((100.0, -250.0), abs=1e-9)
    # One degree of latitude is about 111.1 km at 42 N.
    assert FRAME.to_xy(RIG_REF_LAT_DEG + 1e-3, RIG_REF_LON_DEG)[1] == pytest.approx(111.1, abs=0.1)


def test_builder_picks_the_smallest_node_form_and_latlon_beyond_xy6() -> None:
    points = [latlon(3.0, 4.0), latlon(3.0, 14.0), latlon(3.0, 74.0), latlon(3.0, 474.0)]
    spec = LaneSpec(1, True, 1, points, [(2, 4)])
    lane = build_intersection_map(5, RIG_REF_LAT_DEG, RIG_REF_LON_DEG, [spec]).intersections[0]
    forms = [n.form for n in lane.lanes[0].nodes]
    assert forms == [NodeForm.XY1, NodeForm.XY2, NodeForm.XY5, NodeForm.LAT_LON]


def test_built_map_survives_the_wire_to_the_centimetre() -> None:
    specs = four_leg_lane_specs()
    decoded = decode_frame(encode_frame(four_leg_map()))
    assert isinstance(decoded, MapData)
    geometry = decoded.intersections[0]
    for spec, lane in zip(specs, geometry.lanes, strict=True):
        assert lane.lane_id == spec.lane_id
        decoded_nodes = lane_latlon(geometry, lane)
        for (lat, lon), (lat2, lon2) in zip(spec.nodes_latlon, decoded_nodes, strict=True):
            x, y = FRAME.to_xy(lat, lon)
            x2, y2 = FRAME.to_xy(lat2, lon2)
            assert math.hypot(x - x2, y - y2) < 0.01


def test_builder_marks_ingress_lanes_their_approach_and_connections() -> None:
    geometry = four_leg_map().intersections[0]
    ingress = ingress_lanes(geometry)
    assert [lane.lane_id for lane in ingress] == [1, 3, 5, 7]
    assert [lane.signal_groups for lane in ingress] == [(6,), (8,), (2,), (4,)]
    assert [lane.approach_id for lane in ingress] == [1, 2, 3, 4]
    # The stop bar (first node) of the north leg is 15 m north of the centre, right of
    # southbound traffic (to the west).
    x, y = ingress[0].stop_bar_xy
    assert (x, y) == pytest.approx((-1.75, 15.0), abs=0.01)
    egress = geometry.lane(2)
    assert egress is not None and egress.directional_use is LaneDirection.EGRESS_PATH


def test_lane_widths_come_from_the_intersection_width_and_dwidth() -> None:
    narrow = LaneSpec(1, True, 1, [latlon(0, 10), latlon(0, 60)], lane_width_m=3.5)
    wide = LaneSpec(2, True, 1, [latlon(4, 10), latlon(4, 60)], lane_width_m=4.25)
    geometry = build_intersection_map(5, RIG_REF_LAT_DEG, RIG_REF_LON_DEG, [narrow, wide])
    inter = decode_frame(encode_frame(geometry)).intersections[0]  # type: ignore[union-attr]
    assert inter.lane_width_m == pytest.approx(3.5)
    assert lane_widths_m(inter, inter.lanes[0]) == pytest.approx([3.5, 3.5])
    assert lane_widths_m(inter, inter.lanes[1]) == pytest.approx([4.25, 4.25])


def test_builder_refuses_lanes_with_too_few_nodes() -> None:
    with pytest.raises(ValueError, match="lane 9"):
        build_intersection_map(5, 0.0, 0.0, [LaneSpec(9, True, 1, [(0.0, 0.0)])])


def test_computed_lane_is_its_reference_offset_and_rotated() -> None:
    base = GenericLane(1, [Node(NodeForm.XY2, 0.0, 10.0), Node(NodeForm.XY3, 0.0, 20.0)])
    shifted = GenericLane(2, [], computed=ComputedLane(1, offset_x_m=3.5, offset_y_m=0.0))
    turned = GenericLane(3, [], computed=ComputedLane(1, 0.0, 0.0, rotate_deg=90.0))
    inter = IntersectionGeometry(1, 0, RIG_REF_LAT_DEG, RIG_REF_LON_DEG, [base, shifted, turned])
    assert flat(lane_xy(inter, shifted)) == pytest.approx([3.5, 10.0, 3.5, 30.0])
    # 90 degrees clockwise about the first node: north becomes east.
    assert flat(lane_xy(inter, turned)) == pytest.approx([0.0, 10.0, 20.0, 10.0])
    assert decode_frame(encode_frame(MapData([inter]))) == MapData([inter])


def test_circular_computed_lanes_are_an_error_not_a_hang() -> None:
    a = GenericLane(1, [], computed=ComputedLane(2, 0.0, 0.0))
    b = GenericLane(2, [], computed=ComputedLane(1, 0.0, 0.0))
    inter = IntersectionGeometry(1, 0, 0.0, 0.0, [a, b])
    with pytest.raises(ValueError, match="circular"):
        lane_xy(inter, a)
