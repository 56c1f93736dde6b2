"""Which movements of an intersection cross, and which signal states of two crossing movements
contradict each other: the MAP half of a conflict monitor (jpo-conflictmonitor's
SignalStateConflict).

A movement is one MAP connection: an ingress lane to the egress lane it connects to, governed
by the connection's signal group. Its path is the segment from the ingress lane's stop bar (its
first node) to the egress lane's first node, as jpo-conflictmonitor draws it. Two movements
cross when their paths intersect (not merely touch at an end), or when they converge on the
same egress lane. Movements of one ingress approach never conflict (they are released
together and do not cut across each other), and neither do two of one signal group (a group
has one state: nothing to compare). Connections without a signal group (or group 0, J2735's
"not available") are not checked.

Two crossing movements conflict when both are permitted and at least one is protected,
unless one of them gives way to the other by construction:

- **both protected** (protected-Movement-Allowed): J2735 says a protected movement need not
  yield; two that cross cannot both be protected. Always a conflict.
- **protected against permissive** (permissive-Movement-Allowed or
  caution-Conflicting-Traffic): the permissive movement must yield, but the protected one was
  promised a path clear of conflicting traffic. A conflict, as jpo-conflictmonitor counts it,
  unless the permissive movement yields by construction (below): a flashing-yellow-arrow left
  turn against the oncoming through is the normal case and is not flagged (jpo-conflictmonitor
  needs each such pair listed in its configuration; here the MAP and the rule of the road
  say it).
- **permissive against permissive**: both are told to yield to conflicting traffic, neither
  is promised anything; the standard allows it and jpo-conflictmonitor does not flag it.
  Never a conflict.

A movement gives way to a crossing one by construction when

- the MAP says so: `yieldAllwaysRequired` or `caution` in the connection's or its lane's
  maneuvers (J2735's own way of marking a movement that always yields); or
- it turns left (or U-turns) across the opposing approach (approach headings more than 135
  degrees apart): a left turn yields to oncoming traffic by the rule of the road (Uniform
  Vehicle Code 11-402, right-hand traffic). It does so when its state is permissive, and
  always when its signal group also governs a through movement of its own approach: one group
  has one state, the through's, so a green-ball left turn is sent as protected whatever the
  controller means (the rig's world: groups 2 and 6 release both opposing approaches with
  their permissive lefts).

A protected left arrow with a group of its own against the oncoming through, both protected,
is still a conflict, and so is any pair of movements from crossing approaches.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from enum import Enum

from rlrws.j2735.geometry import XY, IngressLane, ingress_lanes_checked, lane_xy
from rlrws.j2735.messages import (
    AllowedManeuvers,
    Connection,
    IntersectionGeometry,
    MovementPhaseState,
)

PROTECTED = MovementPhaseState.PROTECTED_MOVEMENT_ALLOWED
PERMISSIVE = frozenset(
    {
        MovementPhaseState.PERMISSIVE_MOVEMENT_ALLOWED,
        MovementPhaseState.CAUTION_CONFLICTING_TRAFFIC,
    }
)
"""States that let a movement go but tell it to yield to conflicting traffic."""
PERMITTED = PERMISSIVE | {PROTECTED}

_YIELDING_MANEUVERS = AllowedManeuvers.YIELD_ALWAYS_REQUIRED | AllowedManeuvers.CAUTION
_LEFT_MANEUVERS = AllowedManeuvers.LEFT | AllowedManeuvers.U_TURN
_OPPOSING_RAD = math.radians(135.0)
"""Approaches whose headings differ by more than this face each other (opposing)."""
_TURN_RAD = math.radians(45.0)
"""A movement turning by more than this (to the left: counterclockwise) is a turn; less, through."""


class Turn(Enum):
    LEFT = "left"  # U-turns included: in right-hand traffic they cross the oncoming lanes too
    THROUGH = "through"
    RIGHT = "right"
    UNKNOWN = "unknown"


class Yield(Enum):
    """How a movement gives way to a crossing one by construction."""

    NEVER = "never"
    WHEN_PERMISSIVE = "when permissive"
    ALWAYS = "always"


@dataclass(frozen=True, slots=True)
class Movement:
    """One MAP connection placed in the intersection's local frame (x east, y north, m)."""

    ingress_lane_id: int
    egress_lane_id: int
    signal_group: int
    approach_id: int | None
    start_xy: XY  # the ingress lane's stop bar
    end_xy: XY  # the egress lane's first node
    heading_rad: float | None  # travel direction at the stop bar (None: a one-node lane)
    turn: Turn
    yields_by_map: bool

    def __str__(self) -> str:
        return f"lane {self.ingress_lane_id} -> {self.egress_lane_id}"

    def same_approach(self, other: Movement) -> bool:
        if self.ingress_lane_id == other.ingress_lane_id:
            return True
        return self.approach_id is not None and self.approach_id == other.approach_id

    def opposes(self, other: Movement) -> bool:
        """The two come from approaches that face each other."""
        if self.heading_rad is None or other.heading_rad is None:
            return False
        return abs(_wrap(self.heading_rad - other.heading_rad)) > _OPPOSING_RAD


@dataclass(frozen=True, slots=True)
class Crossing:
    """Two movements of different signal groups and approaches whose paths cross or merge,
    with how each gives way to the other by construction."""

    first: Movement
    second: Movement
    first_yields: Yield
    second_yields: Yield

    @property
    def groups(self) -> tuple[int, int]:
        return self.first.signal_group, self.second.signal_group

    def in_conflict(self, first: MovementPhaseState, second: MovementPhaseState) -> bool:
        """Whether the two states (of `first`'s group, then `second`'s) contradict the
        crossing: both permitted, at least one protected, neither giving way (module doc)."""
        if first not in PERMITTED or second not in PERMITTED:
            return False
        if first is not PROTECTED and second is not PROTECTED:
            return False  # both yield
        return not (_gives_way(self.first_yields, first) or _gives_way(self.second_yields, second))


def _gives_way(how: Yield, state: MovementPhaseState) -> bool:
    return how is Yield.ALWAYS or (how is Yield.WHEN_PERMISSIVE and state is not PROTECTED)


def _wrap(angle_rad: float) -> float:
    """The angle in (-pi, pi]."""
    wrapped = math.remainder(angle_rad, math.tau)
    return math.pi if wrapped == -math.pi else wrapped


def _heading(a: XY, b: XY) -> float | None:
    """Direction from a to b (radians, counterclockwise from east); None if they coincide."""
    dx, dy = b[0] - a[0], b[1] - a[1]
    return math.atan2(dy, dx) if (dx, dy) != (0.0, 0.0) else None


def _turn(connection: Connection, in_rad: float | None, out_rad: float | None) -> Turn:
    """The connection's maneuver where the MAP names one, else the turn from the ingress
    lane's direction at the bar to the egress lane's leaving the intersection."""
    maneuver = connection.maneuver or AllowedManeuvers(0)
    named = [
        turn
        for turn, bits in (
            (Turn.LEFT, _LEFT_MANEUVERS),
            (Turn.THROUGH, AllowedManeuvers.STRAIGHT),
            (Turn.RIGHT, AllowedManeuvers.RIGHT),
        )
        if maneuver & bits
    ]
    if len(named) == 1:
        return named[0]
    if in_rad is None or out_rad is None:
        return Turn.UNKNOWN
    turned = _wrap(out_rad - in_rad)
    if abs(turned) > _OPPOSING_RAD or turned > _TURN_RAD:
        return Turn.LEFT
    return Turn.RIGHT if turned < -_TURN_RAD else Turn.THROUGH


def movements(intersection: IntersectionGeometry) -> list[Movement]:
    """Every connection to an egress lane of this intersection that has a signal group, placed.
    Lanes that cannot be placed (a computed lane without its reference, no reference point)
    are left out, as the matcher leaves them out."""
    egress: dict[int, list[XY]] = {}
    for lane in intersection.lanes:
        try:
            egress[lane.lane_id] = lane_xy(intersection, lane)
        except ValueError:
            continue
    ingress, _ = ingress_lanes_checked(intersection)
    return [
        movement
        for lane in ingress
        for connection in lane.connections
        if (movement := _movement(intersection, lane, connection, egress)) is not None
    ]


def _movement(
    intersection: IntersectionGeometry,
    lane: IngressLane,
    connection: Connection,
    egress: Mapping[int, list[XY]],
) -> Movement | None:
    out = egress.get(connection.lane_id)
    remote = connection.remote_intersection_id not in (None, intersection.id)
    if not connection.signal_group or remote or not out:
        return None
    in_rad = _heading(lane.points_xy[1], lane.points_xy[0])
    out_rad = _heading(out[0], out[1]) if len(out) > 1 else None
    generic = intersection.lane(lane.lane_id)
    none = AllowedManeuvers(0)
    maneuvers = (connection.maneuver or none) | ((generic.maneuvers if generic else None) or none)
    return Movement(
        ingress_lane_id=lane.lane_id,
        egress_lane_id=connection.lane_id,
        signal_group=connection.signal_group,
        approach_id=lane.approach_id,
        start_xy=lane.stop_bar_xy,
        end_xy=out[0],
        heading_rad=in_rad,
        turn=_turn(connection, in_rad, out_rad),
        yields_by_map=bool(maneuvers & _YIELDING_MANEUVERS),
    )


def _cross(p: XY, q: XY, r: XY, s: XY) -> bool:
    """Segments pq and rs intersect at a point inside both (touching ends or running
    parallel, as lanes side by side do, is no crossing)."""
    d = (q[0] - p[0]) * (s[1] - r[1]) - (q[1] - p[1]) * (s[0] - r[0])
    if abs(d) < 1e-9:
        return False
    t = ((r[0] - p[0]) * (s[1] - r[1]) - (r[1] - p[1]) * (s[0] - r[0])) / d
    u = ((r[0] - p[0]) * (q[1] - p[1]) - (r[1] - p[1]) * (q[0] - p[0])) / d
    return 0.0 < t < 1.0 and 0.0 < u < 1.0


def _yields(a: Movement, b: Movement, all_of: list[Movement]) -> Yield:
    """How `a` gives way to `b` by construction (module doc)."""
    if a.yields_by_map:
        return Yield.ALWAYS
    if a.turn is not Turn.LEFT or not a.opposes(b):
        return Yield.NEVER
    green_ball = any(
        m.turn is Turn.THROUGH and m.signal_group == a.signal_group and m.same_approach(a)
        for m in all_of
    )
    return Yield.ALWAYS if green_ball else Yield.WHEN_PERMISSIVE


def crossings(intersection: IntersectionGeometry) -> tuple[Crossing, ...]:
    """Every pair of movements of different approaches and signal groups that cross or
    converge on one egress lane: what a SPaT's states are checked against (`Crossing.in_conflict`).
    Computed once per MAP revision (the caller caches it)."""
    moves = movements(intersection)
    out = []
    for k, a in enumerate(moves):
        for b in moves[k + 1 :]:
            if a.signal_group == b.signal_group or a.same_approach(b):
                continue
            merge = a.egress_lane_id == b.egress_lane_id
            if merge or _cross(a.start_xy, a.end_xy, b.start_xy, b.end_xy):
                out.append(Crossing(a, b, _yields(a, b, moves), _yields(b, a, moves)))
    return tuple(out)


def conflict(
    crossing_pairs: tuple[Crossing, ...], states: Mapping[int, MovementPhaseState]
) -> Crossing | None:
    """The first crossing whose groups' current states (`states`, by signal group) contradict
    it, or None. A group the SPaT does not carry is not judged here."""
    for c in crossing_pairs:
        first, second = states.get(c.first.signal_group), states.get(c.second.signal_group)
        if first is not None and second is not None and c.in_conflict(first, second):
            return c
    return None
