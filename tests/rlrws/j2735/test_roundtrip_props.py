"""Round-trip property tests: decode(encode(m)) == m for every supported message type.

Strategies draw the standard's raw integers and convert them to SI through the same
`units` tables the codec uses, so every generated object is exactly representable.
"""

from __future__ import annotations

from hypothesis import given, settings
from hypothesis import strategies as st

from rlrws.j2735 import units as u
from rlrws.j2735.codec import decode_frame, encode_frame
from rlrws.j2735.messages import (
    AllowedManeuvers,
    BrakeApplied,
    BrakeSystemStatus,
    Bsm,
    BsmCore,
    Connection,
    GenericLane,
    IntersectionGeometry,
    IntersectionState,
    IntersectionStatus,
    LaneDirection,
    MapData,
    MovementEvent,
    MovementPhaseState,
    MovementState,
    Node,
    NodeForm,
    PartII,
    Spat,
    SpeedLimit,
    TransmissionState,
)

PROPS = settings(max_examples=60, deadline=None)

printable = st.characters(min_codepoint=32, max_codepoint=126)
names = st.text(alphabet=printable, min_size=1, max_size=63)
time_marks = st.integers(0, 36111)


def si(quantity: u.Quantity, *, allow_unavailable: bool = True) -> st.SearchStrategy[float | None]:
    values = st.integers(quantity.minimum, quantity.maximum).map(quantity.to_si)
    return values | st.none() if allow_unavailable and quantity.unavailable is not None else values


@st.composite
def movement_events(draw: st.DrawFn) -> MovementEvent:
    phase = draw(st.sampled_from(list(MovementPhaseState)))
    if not draw(st.booleans()):
        return MovementEvent(phase)
    opt = st.none() | time_marks
    return MovementEvent(
        phase,
        min_end=draw(time_marks),
        max_end=draw(opt),
        likely_time=draw(opt),
        confidence=draw(st.none() | st.integers(0, 15)),
        start_time=draw(opt),
        next_time=draw(opt),
    )


movement_states = st.builds(
    MovementState,
    signal_group=st.integers(0, 255),
    events=st.lists(movement_events(), min_size=1, max_size=4),
    name=st.none() | names,
)

intersection_states = st.builds(
    IntersectionState,
    id=st.integers(0, 65535),
    revision=st.integers(0, 127),
    states=st.lists(movement_states, min_size=1, max_size=8),
    status=st.integers(0, (1 << 16) - 1).map(IntersectionStatus),
    moy=st.none() | st.integers(0, 527040),
    timestamp_ms=st.none() | st.integers(0, 65535),
    region=st.none() | st.integers(0, 65535),
    name=st.none() | names,
    enabled_lanes=st.none() | st.lists(st.integers(0, 255), min_size=1, max_size=16),
)

spats = st.builds(
    Spat,
    intersections=st.lists(intersection_states, min_size=1, max_size=3),
    timestamp_moy=st.none() | st.integers(0, 527040),
    name=st.none() | names,
)

enum_names = st.sampled_from(["unavailable", "off", "on"])
bsm_cores = st.builds(
    BsmCore,
    msg_count=st.integers(0, 127),
    temp_id=st.binary(min_size=4, max_size=4),
    dsecond_ms=st.integers(0, 65535),
    lat_deg=si(u.LATITUDE),
    lon_deg=si(u.LONGITUDE),
    elev_m=si(u.ELEVATION),
    speed_mps=si(u.SPEED),
    heading_deg=si(u.HEADING),
    accel_long_mps2=si(u.ACCELERATION),
    accel_lat_mps2=si(u.ACCELERATION),
    accel_vert_mps2=si(u.VERTICAL_ACCELERATION),
    yaw_rate_dps=si(u.YAW_RATE, allow_unavailable=False),
    steering_angle_deg=si(u.STEERING_ANGLE),
    transmission=st.sampled_from(list(TransmissionState)),
    semi_major_m=si(u.SEMI_AXIS),
    semi_minor_m=si(u.SEMI_AXIS),
    semi_major_orientation_deg=si(u.SEMI_MAJOR_ORIENTATION),
    brakes=st.builds(
        BrakeSystemStatus,
        wheel_brakes=st.integers(0, 31).map(BrakeApplied),
        traction=enum_names,
        abs=enum_names,
        scs=enum_names,
        brake_boost=enum_names,
        aux_brakes=enum_names,
    ),
    width_m=si(u.VEHICLE_WIDTH, allow_unavailable=False),
    length_m=si(u.VEHICLE_LENGTH, allow_unavailable=False),
)
bsms = st.builds(
    Bsm,
    core=bsm_cores,
    part_ii=st.lists(
        st.builds(PartII, id=st.integers(0, 63), content=st.binary(min_size=1, max_size=40)),
        max_size=3,
    ),
)


@st.composite
def nodes(draw: st.DrawFn) -> Node:
    form = draw(st.sampled_from(list(NodeForm)))
    d_width = draw(st.none() | si(u.D_WIDTH, allow_unavailable=False))
    d_elev = draw(st.none() | si(u.D_ELEVATION, allow_unavailable=False))
    if form is NodeForm.LAT_LON:
        lat = draw(si(u.LATITUDE, allow_unavailable=False))
        lon = draw(si(u.LONGITUDE, allow_unavailable=False))
        return Node(form, lat_deg=lat, lon_deg=lon, d_width_m=d_width, d_elevation_m=d_elev)
    half = 1 << (u.NODE_FORM_BITS[form.value] - 1)
    x, y = draw(st.tuples(st.integers(-half, half - 1), st.integers(-half, half - 1)))
    return Node(form, u.node_offset_m(x), u.node_offset_m(y), None, None, d_width, d_elev)


maneuvers = st.none() | st.integers(0, (1 << 12) - 1).map(AllowedManeuvers)
connections = st.builds(
    Connection,
    lane_id=st.integers(0, 255),
    signal_group=st.none() | st.integers(0, 255),
    maneuver=maneuvers,
    connection_id=st.none() | st.integers(0, 255),
    remote_intersection_id=st.none(),
    remote_region=st.none(),
    user_class=st.none() | st.integers(0, 255),
)
lanes = st.builds(
    GenericLane,
    lane_id=st.integers(0, 255),
    nodes=st.lists(nodes(), min_size=2, max_size=8),
    directional_use=st.integers(0, 3).map(LaneDirection),
    ingress_approach=st.none() | st.integers(0, 15),
    egress_approach=st.none() | st.integers(0, 15),
    lane_type=st.just("vehicle"),
    lane_type_bits=st.integers(0, (1 << 16) - 1),  # past bit 7: an extended Vehicle
    lane_type_n_bits=st.none() | st.integers(17, 40),  # trailing 0 bits past the flags
    shared_with=st.integers(0, 1023),
    maneuvers=maneuvers,
    connections=st.lists(connections, max_size=4),
    name=st.none() | names,
)
geometries = st.builds(
    IntersectionGeometry,
    id=st.integers(0, 65535),
    revision=st.integers(0, 127),
    ref_lat_deg=si(u.LATITUDE),
    ref_lon_deg=si(u.LONGITUDE),
    lanes=st.lists(lanes, min_size=1, max_size=4),
    ref_elev_m=st.none() | si(u.ELEVATION, allow_unavailable=False),
    lane_width_m=st.none() | si(u.LANE_WIDTH),
    speed_limits=st.none()
    | st.lists(
        st.builds(SpeedLimit, type=st.just("vehicleMaxSpeed"), speed_mps=si(u.VELOCITY)),
        min_size=1,
        max_size=3,
    ),
    region=st.none() | st.integers(0, 65535),
)
maps = st.builds(
    MapData,
    intersections=st.lists(geometries, min_size=1, max_size=2),
    msg_issue_revision=st.integers(0, 127),
    timestamp_moy=st.none() | st.integers(0, 527040),
    layer_type=st.none() | st.sampled_from(["intersectionData", "mixedContent"]),
    layer_id=st.none() | st.integers(0, 100),
)


@PROPS
@given(spats)
def test_spat_round_trip(spat: Spat) -> None:
    assert decode_frame(encode_frame(spat)) == spat


@PROPS
@given(bsms)
def test_bsm_round_trip(bsm: Bsm) -> None:
    assert decode_frame(encode_frame(bsm)) == bsm


@settings(max_examples=30, deadline=None)
@given(maps)
def test_map_round_trip(map_data: MapData) -> None:
    assert decode_frame(encode_frame(map_data)) == map_data


@PROPS
@given(bsms)
def test_bytes_round_trip(bsm: Bsm) -> None:
    data = encode_frame(bsm)
    assert encode_frame(decode_frame(data)) == data
