"""asn1tools values <-> typed messages: the one place where J2735 units become SI.

Decoding maps every value through `rlrws.j2735.units`; encoding maps back and names the
offending field (dotted path from the message) in any EncodeError.
"""

from __future__ import annotations

from enum import StrEnum
from functools import lru_cache
from typing import Any

from rlrws.j2735 import units as u
from rlrws.j2735.errors import DecodeError, EncodeError
from rlrws.j2735.messages import (
    AllowedManeuvers,
    BrakeApplied,
    BrakeSystemStatus,
    Bsm,
    BsmCore,
    ComputedLane,
    Connection,
    GenericLane,
    IntersectionGeometry,
    IntersectionState,
    IntersectionStatus,
    LaneDirection,
    MapData,
    Message,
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

Raw = dict[str, Any]

#: BIT STRING sizes of the LaneTypeAttributes alternatives (vehicle is SIZE(8, ...)).
LANE_TYPE_BITS: dict[str, int] = {
    "vehicle": 8,
    "crosswalk": 16,
    "bikeLane": 16,
    "sidewalk": 16,
    "median": 16,
    "striping": 16,
    "trackedVehicle": 16,
    "parking": 16,
}


# --- BIT STRING <-> flags (flag 1 << n is ASN.1 bit n, the n-th bit on the wire) ------------


def bits_to_int(value: tuple[bytes, int]) -> int:
    data, n_bits = value
    as_int = int.from_bytes(data, "big") >> (len(data) * 8 - n_bits) if n_bits else 0
    return sum(1 << n for n in range(n_bits) if as_int >> (n_bits - 1 - n) & 1)


def int_to_bits(flags: int, n_bits: int, field: str) -> tuple[bytes, int]:
    if not isinstance(flags, int) or flags < 0 or flags >> n_bits:
        raise EncodeError(field, f"{flags!r} does not fit a BIT STRING of {n_bits} bits")
    return _flags_to_bits(flags, n_bits)


@lru_cache(maxsize=256)  # a SPaT's status and a BSM's brakes: the same few flags every time
def _flags_to_bits(flags: int, n_bits: int) -> tuple[bytes, int]:
    as_int = sum(1 << (n_bits - 1 - n) for n in range(n_bits) if flags >> n & 1)
    n_bytes = (n_bits + 7) // 8
    return ((as_int << (n_bytes * 8 - n_bits)).to_bytes(n_bytes, "big"), n_bits)


def _enum_value(cls: type[StrEnum], value: Any, field: str) -> str:
    try:
        return cls(value).value
    except ValueError:
        raise EncodeError(field, f"{value!r} is not a {cls.__name__}") from None


def _put(out: Raw, key: str, value: Any) -> None:
    if value is not None:
        out[key] = value


def _id_out(value: int, region: int | None) -> Raw:
    out: Raw = {"id": value}
    _put(out, "region", region)
    return out


# --- decoding ---------------------------------------------------------------------------------


def message_from_raw(type_name: str, value: Raw) -> Message:
    """The typed message for a decoded MessageFrame value; DecodeError if it cannot be typed."""
    try:
        if type_name == "SPAT":
            return spat_from_raw(value)
        if type_name == "MapData":
            return map_from_raw(value)
        return bsm_from_raw(value)
    except (KeyError, ValueError, TypeError) as exc:
        raise DecodeError(type_name, f"cannot build typed message: {exc!r}") from exc


def spat_from_raw(v: Raw) -> Spat:
    return Spat(
        intersections=[_intersection_state(i) for i in v["intersections"]],
        timestamp_moy=v.get("timeStamp"),
        name=v.get("name"),
    )


def _intersection_state(v: Raw) -> IntersectionState:
    return IntersectionState(
        id=v["id"]["id"],
        region=v["id"].get("region"),
        revision=v["revision"],
        status=IntersectionStatus(bits_to_int(v["status"])),
        moy=v.get("moy"),
        timestamp_ms=v.get("timeStamp"),
        states=[_movement_state(s) for s in v["states"]],
        name=v.get("name"),
        enabled_lanes=list(v["enabledLanes"]) if "enabledLanes" in v else None,
    )


def _movement_state(v: Raw) -> MovementState:
    return MovementState(
        v["signalGroup"], [_movement_event(e) for e in v["state-time-speed"]], v.get("movementName")
    )


_PHASES = {phase.value: phase for phase in MovementPhaseState}
_NO_TIMING: Raw = {}


def _movement_event(v: Raw) -> MovementEvent:
    # Positional construction: this runs for every event of every SPaT (10 Hz per RSU).
    timing = v.get("timing", _NO_TIMING)
    get = timing.get
    return MovementEvent(
        _PHASES[v["eventState"]],
        get("minEndTime"),
        get("maxEndTime"),
        get("likelyTime"),
        get("confidence"),
        get("startTime"),
        get("nextTime"),
    )


def bsm_from_raw(v: Raw) -> Bsm:
    c = v["coreData"]
    acc = c["accelSet"]
    b = c["brakes"]
    core = BsmCore(
        msg_count=c["msgCnt"],
        temp_id=bytes(c["id"]),
        dsecond_ms=c["secMark"],
        lat_deg=u.LATITUDE.to_si(c["lat"]),
        lon_deg=u.LONGITUDE.to_si(c["long"]),
        elev_m=u.ELEVATION.to_si(c["elev"]),
        speed_mps=u.SPEED.to_si(c["speed"]),
        heading_deg=u.HEADING.to_si(c["heading"]),
        accel_long_mps2=u.ACCELERATION.to_si(acc["long"]),
        accel_lat_mps2=u.ACCELERATION.to_si(acc["lat"]),
        accel_vert_mps2=u.VERTICAL_ACCELERATION.to_si(acc["vert"]),
        yaw_rate_dps=u.YAW_RATE.to_si(acc["yaw"]) or 0.0,
        steering_angle_deg=u.STEERING_ANGLE.to_si(c["angle"]),
        transmission=TransmissionState(c["transmission"]),
        semi_major_m=u.SEMI_AXIS.to_si(c["accuracy"]["semiMajor"]),
        semi_minor_m=u.SEMI_AXIS.to_si(c["accuracy"]["semiMinor"]),
        semi_major_orientation_deg=u.SEMI_MAJOR_ORIENTATION.to_si(c["accuracy"]["orientation"]),
        brakes=BrakeSystemStatus(
            wheel_brakes=BrakeApplied(bits_to_int(b["wheelBrakes"])),
            traction=b["traction"],
            abs=b["abs"],
            scs=b["scs"],
            brake_boost=b["brakeBoost"],
            aux_brakes=b["auxBrakes"],
        ),
        width_m=u.VEHICLE_WIDTH.to_si(c["size"]["width"]) or 0.0,
        length_m=u.VEHICLE_LENGTH.to_si(c["size"]["length"]) or 0.0,
    )
    part_ii = [PartII(p["partII-Id"], bytes(p["partII-Value"])) for p in v.get("partII", [])]
    return Bsm(core=core, part_ii=part_ii)


def map_from_raw(v: Raw) -> MapData:
    return MapData(
        intersections=[_intersection_geometry(i) for i in v.get("intersections", [])],
        msg_issue_revision=v["msgIssueRevision"],
        timestamp_moy=v.get("timeStamp"),
        layer_type=v.get("layerType"),
        layer_id=v.get("layerID"),
    )


def _intersection_geometry(v: Raw) -> IntersectionGeometry:
    ref = v["refPoint"]
    limits = v.get("speedLimits")
    return IntersectionGeometry(
        id=v["id"]["id"],
        region=v["id"].get("region"),
        revision=v["revision"],
        ref_lat_deg=u.LATITUDE.to_si(ref["lat"]),
        ref_lon_deg=u.LONGITUDE.to_si(ref["long"]),
        ref_elev_m=u.ELEVATION.to_si(ref["elevation"]) if "elevation" in ref else None,
        lane_width_m=u.LANE_WIDTH.to_si(v["laneWidth"]) if "laneWidth" in v else None,
        speed_limits=[_speed_limit(s) for s in limits] if limits is not None else None,
        lanes=[_lane(lane) for lane in v["laneSet"]],
        name=v.get("name"),
    )


def _speed_limit(v: Raw) -> SpeedLimit:
    return SpeedLimit(type=v["type"], speed_mps=u.VELOCITY.to_si(v["speed"]))


def _extended_size(lane_type: str | None, bits: tuple[bytes, int]) -> int | None:
    """The bit count of lane type attributes sent in more bits than both their root size and
    their flags need (trailing 0 bits of an extended LaneAttributes-Vehicle), else None: kept
    so that the lane re-encodes to the bits it came in."""
    if lane_type is None:
        return None
    needed = max(LANE_TYPE_BITS.get(lane_type, 0), bits_to_int(bits).bit_length())
    return bits[1] if bits[1] > needed else None


def _lane(v: Raw) -> GenericLane:
    attrs = v["laneAttributes"]
    lane_type, lane_bits = attrs["laneType"]
    kind, node_list = v["nodeList"]
    nodes = [_node(n) for n in node_list] if kind == "nodes" else []
    computed = _computed(node_list) if kind == "computed" else None
    maneuvers = v.get("maneuvers")
    return GenericLane(
        lane_id=v["laneID"],
        name=v.get("name"),
        ingress_approach=v.get("ingressApproach"),
        egress_approach=v.get("egressApproach"),
        directional_use=LaneDirection(bits_to_int(attrs["directionalUse"])),
        shared_with=bits_to_int(attrs["sharedWith"]),
        lane_type=lane_type or "unknownExtension",
        lane_type_bits=bits_to_int(lane_bits) if lane_type else 0,
        lane_type_n_bits=_extended_size(lane_type, lane_bits),
        maneuvers=AllowedManeuvers(bits_to_int(maneuvers)) if maneuvers else None,
        nodes=nodes,
        computed=computed,
        connections=[_connection(c) for c in v.get("connectsTo", [])],
        overlays=list(v["overlays"]) if "overlays" in v else None,
    )


def _node(v: Raw) -> Node:
    form, delta = v["delta"]
    attrs = v.get("attributes", {})
    d_width = attrs.get("dWidth")
    d_elev = attrs.get("dElevation")
    common = {
        "d_width_m": u.D_WIDTH.to_si(d_width) if d_width is not None else None,
        "d_elevation_m": u.D_ELEVATION.to_si(d_elev) if d_elev is not None else None,
    }
    if form == "node-LatLon":
        return Node(
            form=NodeForm.LAT_LON,
            lat_deg=u.LATITUDE.to_si(delta["lat"]),
            lon_deg=u.LONGITUDE.to_si(delta["lon"]),
            **common,
        )
    if form not in u.NODE_FORM_BITS:
        raise ValueError(f"node offset form {form!r} (regional) is not modelled")
    return Node(
        form=NodeForm(form),
        x_m=u.node_offset_m(delta["x"]),
        y_m=u.node_offset_m(delta["y"]),
        **common,
    )


def _computed(v: Raw) -> ComputedLane:
    rotate = v.get("rotateXY")
    scale_x = v.get("scaleXaxis")
    scale_y = v.get("scaleYaxis")
    return ComputedLane(
        reference_lane_id=v["referenceLaneId"],
        offset_x_m=u.node_offset_m(v["offsetXaxis"][1]),
        offset_y_m=u.node_offset_m(v["offsetYaxis"][1]),
        rotate_deg=u.ANGLE.to_si(rotate) if rotate is not None else None,
        scale_x=u.SCALE.to_si(scale_x) if scale_x is not None else None,
        scale_y=u.SCALE.to_si(scale_y) if scale_y is not None else None,
    )


def _connection(v: Raw) -> Connection:
    lane = v["connectingLane"]
    remote = v.get("remoteIntersection")
    maneuver = lane.get("maneuver")
    return Connection(
        lane_id=lane["lane"],
        maneuver=AllowedManeuvers(bits_to_int(maneuver)) if maneuver else None,
        signal_group=v.get("signalGroup"),
        connection_id=v.get("connectionID"),
        remote_intersection_id=remote["id"] if remote else None,
        remote_region=remote.get("region") if remote else None,
        user_class=v.get("userClass"),
    )


# --- encoding ---------------------------------------------------------------------------------


def message_to_raw(msg: Message) -> tuple[int, Raw]:
    """(messageId, asn1tools value) for a typed message."""
    if isinstance(msg, Spat):
        return 19, spat_to_raw(msg)
    if isinstance(msg, MapData):
        return 18, map_to_raw(msg)
    if isinstance(msg, Bsm):
        return 20, bsm_to_raw(msg)
    raise EncodeError("message", f"expected Spat, MapData or Bsm, got {type(msg).__name__}")


def spat_to_raw(m: Spat) -> Raw:
    out: Raw = {}
    _put(out, "timeStamp", m.timestamp_moy)
    _put(out, "name", m.name)
    out["intersections"] = [
        _intersection_state_out(i, f"Spat.intersections[{k}]")
        for k, i in enumerate(m.intersections)
    ]
    return out


def _intersection_state_out(i: IntersectionState, path: str) -> Raw:
    out: Raw = {}
    _put(out, "name", i.name)
    out["id"] = _id_out(i.id, i.region)
    out["revision"] = i.revision
    out["status"] = int_to_bits(int(i.status), 16, f"{path}.status")
    _put(out, "moy", i.moy)
    _put(out, "timeStamp", i.timestamp_ms)
    if i.enabled_lanes is not None:
        out["enabledLanes"] = list(i.enabled_lanes)
    out["states"] = [_movement_state_out(s, f"{path}.states[{k}]") for k, s in enumerate(i.states)]
    return out


def _movement_state_out(s: MovementState, path: str) -> Raw:
    out: Raw = {}
    _put(out, "movementName", s.name)
    out["signalGroup"] = s.signal_group
    out["state-time-speed"] = [
        _movement_event_out(e, f"{path}.events[{k}]") for k, e in enumerate(s.events)
    ]
    return out


def _movement_event_out(e: MovementEvent, path: str) -> Raw:
    out: Raw = {"eventState": _enum_value(MovementPhaseState, e.phase, f"{path}.phase")}
    others = (e.start_time, e.max_end, e.likely_time, e.confidence, e.next_time)
    if e.min_end is None:
        if any(t is not None for t in others):
            raise EncodeError(f"{path}.min_end", "minEndTime is mandatory once timing is given")
        return out
    timing: Raw = {}
    _put(timing, "startTime", e.start_time)
    timing["minEndTime"] = e.min_end
    _put(timing, "maxEndTime", e.max_end)
    _put(timing, "likelyTime", e.likely_time)
    _put(timing, "confidence", e.confidence)
    _put(timing, "nextTime", e.next_time)
    out["timing"] = timing
    return out


def bsm_to_raw(m: Bsm) -> Raw:
    c = m.core
    p = "Bsm.core"
    b = c.brakes
    core: Raw = {
        "msgCnt": c.msg_count,
        "id": bytes(c.temp_id),
        "secMark": c.dsecond_ms,
        "lat": u.LATITUDE.from_si(c.lat_deg, f"{p}.lat_deg"),
        "long": u.LONGITUDE.from_si(c.lon_deg, f"{p}.lon_deg"),
        "elev": u.ELEVATION.from_si(c.elev_m, f"{p}.elev_m"),
        "accuracy": {
            "semiMajor": u.SEMI_AXIS.from_si(c.semi_major_m, f"{p}.semi_major_m"),
            "semiMinor": u.SEMI_AXIS.from_si(c.semi_minor_m, f"{p}.semi_minor_m"),
            "orientation": u.SEMI_MAJOR_ORIENTATION.from_si(
                c.semi_major_orientation_deg, f"{p}.semi_major_orientation_deg"
            ),
        },
        "transmission": _enum_value(TransmissionState, c.transmission, f"{p}.transmission"),
        "speed": u.SPEED.from_si(c.speed_mps, f"{p}.speed_mps"),
        "heading": u.HEADING.from_si(c.heading_deg, f"{p}.heading_deg"),
        "angle": u.STEERING_ANGLE.from_si(c.steering_angle_deg, f"{p}.steering_angle_deg"),
        "accelSet": {
            "long": u.ACCELERATION.from_si(c.accel_long_mps2, f"{p}.accel_long_mps2"),
            "lat": u.ACCELERATION.from_si(c.accel_lat_mps2, f"{p}.accel_lat_mps2"),
            "vert": u.VERTICAL_ACCELERATION.from_si(c.accel_vert_mps2, f"{p}.accel_vert_mps2"),
            "yaw": u.YAW_RATE.from_si(c.yaw_rate_dps, f"{p}.yaw_rate_dps"),
        },
        "brakes": {
            "wheelBrakes": int_to_bits(int(b.wheel_brakes), 5, f"{p}.brakes.wheel_brakes"),
            "traction": b.traction,
            "abs": b.abs,
            "scs": b.scs,
            "brakeBoost": b.brake_boost,
            "auxBrakes": b.aux_brakes,
        },
        "size": {
            "width": u.VEHICLE_WIDTH.from_si(c.width_m, f"{p}.width_m"),
            "length": u.VEHICLE_LENGTH.from_si(c.length_m, f"{p}.length_m"),
        },
    }
    out: Raw = {"coreData": core}
    if m.part_ii:
        out["partII"] = [{"partII-Id": x.id, "partII-Value": bytes(x.content)} for x in m.part_ii]
    return out


def map_to_raw(m: MapData) -> Raw:
    out: Raw = {}
    _put(out, "timeStamp", m.timestamp_moy)
    out["msgIssueRevision"] = m.msg_issue_revision
    _put(out, "layerType", m.layer_type)
    _put(out, "layerID", m.layer_id)
    if m.intersections:
        out["intersections"] = [
            _intersection_geometry_out(g, f"MapData.intersections[{k}]")
            for k, g in enumerate(m.intersections)
        ]
    return out


def _intersection_geometry_out(g: IntersectionGeometry, path: str) -> Raw:
    out: Raw = {}
    _put(out, "name", g.name)
    out["id"] = _id_out(g.id, g.region)
    out["revision"] = g.revision
    ref: Raw = {
        "lat": u.LATITUDE.from_si(g.ref_lat_deg, f"{path}.ref_lat_deg"),
        "long": u.LONGITUDE.from_si(g.ref_lon_deg, f"{path}.ref_lon_deg"),
    }
    if g.ref_elev_m is not None:
        ref["elevation"] = u.ELEVATION.from_si(g.ref_elev_m, f"{path}.ref_elev_m")
    out["refPoint"] = ref
    if g.lane_width_m is not None:
        out["laneWidth"] = u.LANE_WIDTH.from_si(g.lane_width_m, f"{path}.lane_width_m")
    if g.speed_limits is not None:
        out["speedLimits"] = [
            {"type": s.type, "speed": u.VELOCITY.from_si(s.speed_mps, f"{path}.speed_limits[{k}]")}
            for k, s in enumerate(g.speed_limits)
        ]
    out["laneSet"] = [_lane_out(lane, f"{path}.lanes[{k}]") for k, lane in enumerate(g.lanes)]
    return out


def _lane_out(lane: GenericLane, path: str) -> Raw:
    out: Raw = {"laneID": lane.lane_id}
    _put(out, "name", lane.name)
    _put(out, "ingressApproach", lane.ingress_approach)
    _put(out, "egressApproach", lane.egress_approach)
    n_type_bits = LANE_TYPE_BITS.get(lane.lane_type)
    if n_type_bits is None:
        raise EncodeError(f"{path}.lane_type", f"unknown lane type {lane.lane_type!r}")
    n_type_bits = lane.lane_type_n_bits or max(n_type_bits, int(lane.lane_type_bits).bit_length())
    out["laneAttributes"] = {
        "directionalUse": int_to_bits(int(lane.directional_use), 2, f"{path}.directional_use"),
        "sharedWith": int_to_bits(lane.shared_with, 10, f"{path}.shared_with"),
        "laneType": (
            lane.lane_type,
            int_to_bits(lane.lane_type_bits, n_type_bits, f"{path}.lane_type_bits"),
        ),
    }
    if lane.maneuvers is not None:
        out["maneuvers"] = int_to_bits(int(lane.maneuvers), 12, f"{path}.maneuvers")
    if lane.computed is not None:
        if lane.nodes:
            raise EncodeError(f"{path}.nodes", "a computed lane carries no nodes of its own")
        out["nodeList"] = ("computed", _computed_out(lane.computed, f"{path}.computed"))
    else:
        out["nodeList"] = (
            "nodes",
            [_node_out(n, f"{path}.nodes[{k}]") for k, n in enumerate(lane.nodes)],
        )
    if lane.connections:
        out["connectsTo"] = [
            _connection_out(c, f"{path}.connections[{k}]") for k, c in enumerate(lane.connections)
        ]
    if lane.overlays is not None:
        out["overlays"] = list(lane.overlays)
    return out


def _node_out(n: Node, path: str) -> Raw:
    form = NodeForm(_enum_value(NodeForm, n.form, f"{path}.form"))
    if form is NodeForm.LAT_LON:
        delta: Raw = {
            "lon": u.LONGITUDE.from_si(n.lon_deg, f"{path}.lon_deg"),
            "lat": u.LATITUDE.from_si(n.lat_deg, f"{path}.lat_deg"),
        }
    else:
        bits = u.NODE_FORM_BITS[form.value]
        delta = {}
        for axis, value in (("x", n.x_m), ("y", n.y_m)):
            cm = u.node_offset_cm(value, f"{path}.{axis}_m")
            if not -(1 << (bits - 1)) <= cm < 1 << (bits - 1):
                raise EncodeError(f"{path}.{axis}_m", f"{value!r} m does not fit {form.value}")
            delta[axis] = cm
    out: Raw = {"delta": (form.value, delta)}
    attrs: Raw = {}
    if n.d_width_m is not None:
        attrs["dWidth"] = u.D_WIDTH.from_si(n.d_width_m, f"{path}.d_width_m")
    if n.d_elevation_m is not None:
        attrs["dElevation"] = u.D_ELEVATION.from_si(n.d_elevation_m, f"{path}.d_elevation_m")
    if attrs:
        out["attributes"] = attrs
    return out


def _computed_out(c: ComputedLane, path: str) -> Raw:
    def offset(value_m: float, field: str) -> tuple[str, int]:
        cm = u.node_offset_cm(value_m, field)
        if abs(cm) <= u.DRIVEN_LINE_SMALL_CM:
            return ("small", cm)
        if abs(cm) <= u.DRIVEN_LINE_LARGE_CM:
            return ("large", cm)
        raise EncodeError(field, f"{value_m!r} m exceeds the DrivenLineOffsetLg range")

    out: Raw = {
        "referenceLaneId": c.reference_lane_id,
        "offsetXaxis": offset(c.offset_x_m, f"{path}.offset_x_m"),
        "offsetYaxis": offset(c.offset_y_m, f"{path}.offset_y_m"),
    }
    if c.rotate_deg is not None:
        out["rotateXY"] = u.ANGLE.from_si(c.rotate_deg, f"{path}.rotate_deg")
    if c.scale_x is not None:
        out["scaleXaxis"] = u.SCALE.from_si(c.scale_x, f"{path}.scale_x")
    if c.scale_y is not None:
        out["scaleYaxis"] = u.SCALE.from_si(c.scale_y, f"{path}.scale_y")
    return out


def _connection_out(c: Connection, path: str) -> Raw:
    lane: Raw = {"lane": c.lane_id}
    if c.maneuver is not None:
        lane["maneuver"] = int_to_bits(int(c.maneuver), 12, f"{path}.maneuver")
    out: Raw = {"connectingLane": lane}
    if c.remote_intersection_id is not None:
        out["remoteIntersection"] = _id_out(c.remote_intersection_id, c.remote_region)
    _put(out, "signalGroup", c.signal_group)
    _put(out, "userClass", c.user_class)
    _put(out, "connectionID", c.connection_id)
    return out
