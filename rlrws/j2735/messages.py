"""Typed J2735 messages for the simulators and the warner, in SI units.

These are what `decode_frame` returns and `encode_frame` takes. Quantities are SI (m, m/s,
m/s^2, degrees) with None for "unavailable"; identifiers, counters and J2735 time fields
(MinuteOfTheYear, DSecond in ms, TimeMark in tenths of a second of the hour) stay as the
standard's integers, because turning them into instants needs a reference time (see
`rlrws.j2735.timefields`). The conversions live in `rlrws.j2735.typed_codec`.

What the typed objects leave out (advisory speeds, maneuver assist, road segments,
restriction lists, node attributes other than dWidth/dElevation, regional extensions) is
still on the wire and in the canonical JSON form (`rlrws.j2735.canonical`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import IntFlag, StrEnum
from typing import NamedTuple


class IntersectionRef(NamedTuple):
    """IntersectionReferenceID: an intersection id is unique only within its road regulator's
    region (`region` None: sent without one). What SPaT and MAP are matched and kept by."""

    region: int | None
    id: int

    def __str__(self) -> str:
        return str(self.id) if self.region is None else f"{self.region}/{self.id}"


# --- SPaT -----------------------------------------------------------------------------------


class MovementPhaseState(StrEnum):
    """J2735 MovementPhaseState, valued by its ASN.1 identifier."""

    UNAVAILABLE = "unavailable"
    DARK = "dark"
    STOP_THEN_PROCEED = "stop-Then-Proceed"
    STOP_AND_REMAIN = "stop-And-Remain"
    PRE_MOVEMENT = "pre-Movement"
    PERMISSIVE_MOVEMENT_ALLOWED = "permissive-Movement-Allowed"
    PROTECTED_MOVEMENT_ALLOWED = "protected-Movement-Allowed"
    PERMISSIVE_CLEARANCE = "permissive-clearance"
    PROTECTED_CLEARANCE = "protected-clearance"
    CAUTION_CONFLICTING_TRAFFIC = "caution-Conflicting-Traffic"


class IntersectionStatus(IntFlag):
    """IntersectionStatusObject; flag 1 << n is the standard's bit n."""

    MANUAL_CONTROL_IS_ENABLED = 1 << 0
    STOP_TIME_IS_ACTIVATED = 1 << 1
    FAILURE_FLASH = 1 << 2
    PREEMPT_IS_ACTIVE = 1 << 3
    SIGNAL_PRIORITY_IS_ACTIVE = 1 << 4
    FIXED_TIME_OPERATION = 1 << 5
    TRAFFIC_DEPENDENT_OPERATION = 1 << 6
    STANDBY_OPERATION = 1 << 7
    FAILURE_MODE = 1 << 8
    OFF = 1 << 9
    RECENT_MAP_MESSAGE_UPDATE = 1 << 10
    RECENT_CHANGE_IN_MAP_ASSIGNED_LANES_IDS_USED = 1 << 11
    NO_VALID_MAP_IS_AVAILABLE_AT_THIS_TIME = 1 << 12
    NO_VALID_SPAT_IS_AVAILABLE_AT_THIS_TIME = 1 << 13


@dataclass(frozen=True, slots=True)
class MovementEvent:
    """One phase of a signal group and its TimeChangeDetails (TimeMark values or None).

    `min_end` is the standard's mandatory minEndTime: when it is None no timing is sent at
    all, and giving any other time without it is an encoding error.
    """

    phase: MovementPhaseState
    min_end: int | None = None
    max_end: int | None = None
    likely_time: int | None = None
    confidence: int | None = None
    start_time: int | None = None
    next_time: int | None = None


@dataclass(frozen=True, slots=True)
class MovementState:
    signal_group: int
    events: list[MovementEvent]
    name: str | None = None


@dataclass(frozen=True, slots=True)
class IntersectionState:
    """One intersection's SPaT. `moy` MinuteOfTheYear, `timestamp_ms` DSecond (ms)."""

    id: int
    revision: int
    states: list[MovementState]
    status: IntersectionStatus = IntersectionStatus(0)
    moy: int | None = None
    timestamp_ms: int | None = None
    region: int | None = None
    name: str | None = None
    enabled_lanes: list[int] | None = None

    @property
    def ref(self) -> IntersectionRef:
        return IntersectionRef(self.region, self.id)


@dataclass(frozen=True, slots=True)
class Spat:
    intersections: list[IntersectionState]
    timestamp_moy: int | None = None
    name: str | None = None


# --- BSM ------------------------------------------------------------------------------------


class TransmissionState(StrEnum):
    NEUTRAL = "neutral"
    PARK = "park"
    FORWARD_GEARS = "forwardGears"
    REVERSE_GEARS = "reverseGears"
    RESERVED1 = "reserved1"
    RESERVED2 = "reserved2"
    RESERVED3 = "reserved3"
    UNAVAILABLE = "unavailable"


class BrakeApplied(IntFlag):
    """BrakeAppliedStatus; flag 1 << n is the standard's bit n."""

    UNAVAILABLE = 1 << 0
    LEFT_FRONT = 1 << 1
    LEFT_REAR = 1 << 2
    RIGHT_FRONT = 1 << 3
    RIGHT_REAR = 1 << 4


@dataclass(frozen=True, slots=True)
class BrakeSystemStatus:
    """Brake states; the enumerations are the standard's identifiers ("unavailable", "on"...)."""

    wheel_brakes: BrakeApplied = BrakeApplied.UNAVAILABLE
    traction: str = "unavailable"
    abs: str = "unavailable"
    scs: str = "unavailable"
    brake_boost: str = "unavailable"
    aux_brakes: str = "unavailable"


@dataclass(frozen=True, slots=True)
class BsmCore:
    """BSMcoreData in SI. None means the standard's "unavailable" value."""

    msg_count: int
    temp_id: bytes
    dsecond_ms: int
    lat_deg: float | None
    lon_deg: float | None
    elev_m: float | None = None
    speed_mps: float | None = None
    heading_deg: float | None = None
    accel_long_mps2: float | None = None
    accel_lat_mps2: float | None = None
    accel_vert_mps2: float | None = None
    yaw_rate_dps: float = 0.0
    steering_angle_deg: float | None = None
    transmission: TransmissionState = TransmissionState.UNAVAILABLE
    semi_major_m: float | None = None
    semi_minor_m: float | None = None
    semi_major_orientation_deg: float | None = None
    brakes: BrakeSystemStatus = field(default_factory=BrakeSystemStatus)
    width_m: float = 0.0
    length_m: float = 0.0


@dataclass(frozen=True, slots=True)
class PartII:
    """One BSM Part II content, left encoded: `content` is the open type's octets."""

    id: int
    content: bytes


@dataclass(frozen=True, slots=True)
class Bsm:
    core: BsmCore
    part_ii: list[PartII] = field(default_factory=list)


# --- MAP ------------------------------------------------------------------------------------


class NodeForm(StrEnum):
    """The NodeOffsetPointXY alternatives this codec models."""

    XY1 = "node-XY1"
    XY2 = "node-XY2"
    XY3 = "node-XY3"
    XY4 = "node-XY4"
    XY5 = "node-XY5"
    XY6 = "node-XY6"
    LAT_LON = "node-LatLon"


class LaneDirection(IntFlag):
    INGRESS_PATH = 1 << 0
    EGRESS_PATH = 1 << 1


class AllowedManeuvers(IntFlag):
    STRAIGHT = 1 << 0
    LEFT = 1 << 1
    RIGHT = 1 << 2
    U_TURN = 1 << 3
    LEFT_TURN_ON_RED = 1 << 4
    RIGHT_TURN_ON_RED = 1 << 5
    LANE_CHANGE = 1 << 6
    NO_STOPPING = 1 << 7
    YIELD_ALWAYS_REQUIRED = 1 << 8
    GO_WITH_HALT = 1 << 9
    CAUTION = 1 << 10
    RESERVED1 = 1 << 11


@dataclass(frozen=True, slots=True)
class Node:
    """One lane node. XY forms: offset (m) from the previous node (the first node: from the
    reference point), x east, y north. node-LatLon: an absolute position."""

    form: NodeForm
    x_m: float = 0.0
    y_m: float = 0.0
    lat_deg: float | None = None
    lon_deg: float | None = None
    d_width_m: float | None = None
    d_elevation_m: float | None = None


@dataclass(frozen=True, slots=True)
class ComputedLane:
    """A lane copied from `reference_lane_id`: offset, then rotated and scaled about its
    first node."""

    reference_lane_id: int
    offset_x_m: float
    offset_y_m: float
    rotate_deg: float | None = None
    scale_x: float | None = None
    scale_y: float | None = None


SIGNAL_GROUP_NOT_AVAILABLE = 0
"""SignalGroupID 0: J2735's "not available" (no signal group governs the movement)."""


@dataclass(frozen=True, slots=True)
class Connection:
    """ConnectsTo entry: the lane reached at the stop line and the signal group governing it
    (`governing_group`: None when it names none, or J2735's 0, "not available")."""

    lane_id: int
    signal_group: int | None = None
    maneuver: AllowedManeuvers | None = None
    connection_id: int | None = None
    remote_intersection_id: int | None = None
    remote_region: int | None = None
    user_class: int | None = None

    @property
    def governing_group(self) -> int | None:
        """The signal group a SPaT must carry for this movement (None: no signal governs it)."""
        if self.signal_group == SIGNAL_GROUP_NOT_AVAILABLE:
            return None
        return self.signal_group


@dataclass(frozen=True, slots=True)
class GenericLane:
    """One lane. Lanes are described from the stop line outwards: an ingress lane's first
    node is its stop bar."""

    lane_id: int
    nodes: list[Node]
    directional_use: LaneDirection = LaneDirection(0)
    ingress_approach: int | None = None
    egress_approach: int | None = None
    lane_type: str = "vehicle"
    lane_type_bits: int = 0
    #: Bits the lane type attributes were sent in where that is more than both the type's root
    #: size and the set flags need (an extended LaneAttributes-Vehicle with trailing 0 bits);
    #: None: the root size, or as many bits as the flags need.
    lane_type_n_bits: int | None = None
    shared_with: int = 0
    maneuvers: AllowedManeuvers | None = None
    connections: list[Connection] = field(default_factory=list)
    computed: ComputedLane | None = None
    name: str | None = None
    overlays: list[int] | None = None

    @property
    def is_ingress(self) -> bool:
        return bool(self.directional_use & LaneDirection.INGRESS_PATH)


@dataclass(frozen=True, slots=True)
class SpeedLimit:
    type: str
    speed_mps: float | None


@dataclass(frozen=True, slots=True)
class IntersectionGeometry:
    id: int
    revision: int
    ref_lat_deg: float | None
    ref_lon_deg: float | None
    lanes: list[GenericLane]
    ref_elev_m: float | None = None
    lane_width_m: float | None = None
    speed_limits: list[SpeedLimit] | None = None
    region: int | None = None
    name: str | None = None

    @property
    def ref(self) -> IntersectionRef:
        return IntersectionRef(self.region, self.id)

    def lane(self, lane_id: int) -> GenericLane | None:
        return next((lane for lane in self.lanes if lane.lane_id == lane_id), None)


@dataclass(frozen=True, slots=True)
class MapData:
    intersections: list[IntersectionGeometry]
    msg_issue_revision: int = 0
    timestamp_moy: int | None = None
    layer_type: str | None = None
    layer_id: int | None = None

    def intersection(self, intersection_id: int) -> IntersectionGeometry | None:
        return next((i for i in self.intersections if i.id == intersection_id), None)


Message = Spat | MapData | Bsm
