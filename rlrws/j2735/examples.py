"""Representative messages of the rig: a four-leg intersection MAP, its SPaT and a BSM.

The benchmark measures these, and the tests use them; they are built with the same public
builders the simulators use, so they look like what the rig puts on the bus.
"""

from __future__ import annotations

import math
from datetime import datetime

from rlrws.j2735.geometry import LaneSpec, LocalFrame, build_intersection_map
from rlrws.j2735.messages import (
    Bsm,
    BsmCore,
    IntersectionState,
    MapData,
    MovementEvent,
    MovementPhaseState,
    MovementState,
    Spat,
    TransmissionState,
)
from rlrws.j2735.timefields import moy_and_dsecond, time_mark

RIG_INTERSECTION_ID = 1001
RIG_REF_LAT_DEG = 42.2936
RIG_REF_LON_DEG = -83.7166
STOP_BAR_FROM_CENTRE_M = 15.0
LANE_HALF_OFFSET_M = 1.75
#: Leg bearings from the centre outwards (N, E, S, W) and the through signal group of the
#: ingress lane on that leg (NEMA-style: 2/6 north-south, 4/8 east-west).
LEGS: tuple[tuple[float, int], ...] = ((0.0, 6), (90.0, 8), (180.0, 2), (270.0, 4))


def four_leg_lane_specs(
    ref_lat_deg: float = RIG_REF_LAT_DEG,
    ref_lon_deg: float = RIG_REF_LON_DEG,
    leg_length_m: float = 200.0,
    node_spacing_m: float = 50.0,
) -> list[LaneSpec]:
    """One ingress and one egress lane per leg, right-hand traffic; ingress lane 2k+1 on
    leg k goes straight to egress lane 2j+2 of the opposite leg j under the leg's group."""
    frame = LocalFrame(ref_lat_deg, ref_lon_deg)
    n_nodes = int(leg_length_m // node_spacing_m) + 1
    specs = []
    for k, (bearing_deg, group) in enumerate(LEGS):
        opposite = (k + 2) % len(LEGS)
        ingress = _leg_nodes(frame, bearing_deg, +1.0, n_nodes, node_spacing_m)
        egress = _leg_nodes(frame, bearing_deg, -1.0, n_nodes, node_spacing_m)
        specs.append(LaneSpec(2 * k + 1, True, k + 1, ingress, [(2 * opposite + 2, group)]))
        specs.append(LaneSpec(2 * k + 2, False, k + 1, egress))
    return specs


def _leg_nodes(
    frame: LocalFrame, bearing_deg: float, side: float, n_nodes: int, spacing_m: float
) -> list[tuple[float, float]]:
    """Nodes from the stop bar outwards along a leg, `side` +1 right of inbound traffic
    (the ingress lane), -1 left of it (the egress lane)."""
    b = math.radians(bearing_deg)
    out_x, out_y = math.sin(b), math.cos(b)
    right_x, right_y = -math.cos(b), math.sin(b)  # right of a vehicle driving inwards
    points = []
    for i in range(n_nodes):
        along = STOP_BAR_FROM_CENTRE_M + i * spacing_m
        x = along * out_x + side * LANE_HALF_OFFSET_M * right_x
        y = along * out_y + side * LANE_HALF_OFFSET_M * right_y
        points.append(frame.to_latlon(x, y))
    return points


def four_leg_map() -> MapData:
    return build_intersection_map(
        RIG_INTERSECTION_ID, RIG_REF_LAT_DEG, RIG_REF_LON_DEG, four_leg_lane_specs()
    )


def rig_spat(utc: datetime) -> Spat:
    """The rig's SPaT at `utc`: groups 1..8, the through groups 2/6 green, others red."""
    moy, dsecond_ms = moy_and_dsecond(utc)
    now_tm = time_mark(utc)
    states = []
    for group in range(1, 9):
        green = group in (2, 6)
        phase = (
            MovementPhaseState.PROTECTED_MOVEMENT_ALLOWED
            if green
            else MovementPhaseState.STOP_AND_REMAIN
        )
        end = (now_tm + (120 if green else 420)) % 36000
        states.append(
            MovementState(group, [MovementEvent(phase, min_end=end, max_end=end, likely_time=end)])
        )
    return Spat(
        [
            IntersectionState(
                id=RIG_INTERSECTION_ID,
                revision=1,
                states=states,
                moy=moy,
                timestamp_ms=dsecond_ms,
            )
        ]
    )


def rig_bsm(dsecond_ms: int = 12_345) -> Bsm:
    return Bsm(
        BsmCore(
            msg_count=7,
            temp_id=b"\x12\x34\x56\x78",
            dsecond_ms=dsecond_ms,
            lat_deg=RIG_REF_LAT_DEG - 0.0009,
            lon_deg=RIG_REF_LON_DEG + 0.00002,
            elev_m=270.3,
            speed_mps=13.4,
            heading_deg=0.0,
            accel_long_mps2=-0.5,
            accel_lat_mps2=0.0,
            accel_vert_mps2=0.0,
            transmission=TransmissionState.FORWARD_GEARS,
            semi_major_m=1.5,
            semi_minor_m=1.0,
            semi_major_orientation_deg=0.0,
            width_m=1.8,
            length_m=4.5,
        )
    )
