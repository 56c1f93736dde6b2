"""Which movements of a MAP cross, and which states of two crossing movements conflict."""

from __future__ import annotations

import pytest

from rlrws.j2735.conflicts import Turn, Yield, conflict, crossings, movements
from rlrws.j2735.messages import (
    AllowedManeuvers,
    Connection,
    GenericLane,
    IntersectionGeometry,
    LaneDirection,
    MovementPhaseState,
    Node,
    NodeForm,
)

PROTECTED = MovementPhaseState.PROTECTED_MOVEMENT_ALLOWED
PERMISSIVE = MovementPhaseState.PERMISSIVE_MOVEMENT_ALLOWED
RED = MovementPhaseState.STOP_AND_REMAIN
YELLOW = MovementPhaseState.PROTECTED_CLEARANCE

Points = list[tuple[float, float]]


def lane(
    lane_id: int,
    points: Points,
    approach: int,
    connects: list[Connection] | None = None,
    maneuvers: AllowedManeuvers | None = None,
) -> GenericLane:
    """A lane through `points` (absolute x east, y north, m): its nodes carry the offsets from
    the previous node, the first from the reference point. Connections make it an ingress."""
    nodes, last = [], (0.0, 0.0)
    for x, y in points:
        nodes.append(Node(NodeForm.XY6, x_m=x - last[0], y_m=y - last[1]))
        last = (x, y)
    ingress = connects is not None
    return GenericLane(
        lane_id=lane_id,
        nodes=nodes,
        directional_use=LaneDirection.INGRESS_PATH if ingress else LaneDirection.EGRESS_PATH,
        ingress_approach=approach if ingress else None,
        egress_approach=None if ingress else approach,
        maneuvers=maneuvers,
        connections=connects or [],
    )


def to(lane_id: int, group: int | None, maneuver: AllowedManeuvers | None = None) -> Connection:
    return Connection(lane_id=lane_id, signal_group=group, maneuver=maneuver)


# A four-leg junction, right-hand traffic, stop bars 10 m from the centre. Approach 1 (south,
# northbound) has a through/right lane (group 2) and a left lane: by default its left turn
# shares group 2 with the through (a green ball). Approach 3 (north, southbound) group 6, 2
# (east, westbound) group 4, 4 (west, eastbound) group 8; their lanes go through.
EGRESS = [
    lane(11, [(-2.0, -10.0), (-2.0, -200.0)], 1),  # leaving southwards
    lane(13, [(10.0, -2.0), (200.0, -2.0)], 2),  # leaving eastwards
    lane(15, [(2.0, 10.0), (2.0, 200.0)], 3),  # leaving northwards
    lane(17, [(-10.0, 2.0), (-200.0, 2.0)], 4),  # leaving westwards
]


def junction(
    south_left: Connection | None = None,
    west_through: Connection | None = None,
    west_maneuvers: AllowedManeuvers | None = None,
) -> IntersectionGeometry:
    west_through = west_through or to(13, 8)
    ingress = [
        lane(1, [(4.0, -10.0), (4.0, -200.0)], 1, [to(15, 2), to(13, 2)]),  # through, right
        lane(2, [(1.0, -10.0), (1.0, -200.0)], 1, [south_left or to(17, 2)]),  # left
        lane(5, [(-4.0, 10.0), (-4.0, 200.0)], 3, [to(11, 6)]),  # through
        lane(3, [(10.0, 4.0), (200.0, 4.0)], 2, [to(17, 4)]),  # through
        lane(7, [(-10.0, -4.0), (-200.0, -4.0)], 4, [west_through], west_maneuvers),
    ]
    return IntersectionGeometry(
        id=7, revision=1, ref_lat_deg=44.7, ref_lon_deg=-93.4, lanes=ingress + EGRESS
    )


def pairs(intersection: IntersectionGeometry) -> set[tuple[str, str]]:
    return {(str(c.first), str(c.second)) for c in crossings(intersection)}


def test_turns_are_read_from_the_geometry_unless_the_map_names_the_maneuver() -> None:
    turns = {(m.ingress_lane_id, m.egress_lane_id): m.turn for m in movements(junction())}
    assert turns[(1, 15)] is Turn.THROUGH and turns[(1, 13)] is Turn.RIGHT
    assert turns[(2, 17)] is Turn.LEFT
    named = junction(south_left=to(17, 2, AllowedManeuvers.STRAIGHT))
    assert {m.egress_lane_id: m.turn for m in movements(named)}[17] is Turn.THROUGH


def test_paths_that_intersect_or_share_an_egress_lane_cross_the_others_do_not() -> None:
    found = pairs(junction())
    assert ("lane 1 -> 15", "lane 3 -> 17") in found  # northbound and westbound through
    assert ("lane 1 -> 15", "lane 7 -> 13") in found  # northbound and eastbound through
    assert ("lane 1 -> 13", "lane 7 -> 13") in found  # right turn merging into the through
    assert ("lane 2 -> 17", "lane 5 -> 11") in found  # left turn across the oncoming through
    # opposing throughs run side by side; a right turn stays in its corner
    assert ("lane 1 -> 15", "lane 5 -> 11") not in found
    assert ("lane 1 -> 13", "lane 5 -> 11") not in found
    # one approach's movements are released together: never a crossing, nor are two lanes of it
    assert not any(a.startswith("lane 1 ") and b.startswith("lane 2 ") for a, b in found)


def test_connections_without_a_signal_group_or_with_group_0_are_not_checked() -> None:
    for group in (None, 0):
        placed = movements(junction(west_through=to(13, group)))
        assert 7 not in {m.ingress_lane_id for m in placed}


def test_crossing_approaches_conflict_when_both_protected_or_protected_against_permissive() -> None:
    c = crossings(junction())
    for s2, s8, conflicting in [
        (PROTECTED, PROTECTED, True),
        (PROTECTED, PERMISSIVE, True),  # the protected one was promised a clear path
        (PERMISSIVE, PROTECTED, True),
        (PERMISSIVE, PERMISSIVE, False),  # both told to yield
        (PROTECTED, RED, False),
        (PROTECTED, YELLOW, False),
    ]:
        found = conflict(c, {2: s2, 8: s8, 4: RED, 6: RED})
        assert (found is not None) is conflicting, (s2, s8)
        if found is not None:
            assert set(found.groups) == {2, 8}


def test_a_green_ball_left_turn_gives_way_to_the_oncoming_through() -> None:
    """Its group is its approach's through's: protected in the SPaT, permissive by the rule
    of the road. Groups 2 and 6 (opposing approaches) may run together."""
    c = crossings(junction())
    left = next(x for x in c if set(x.groups) == {2, 6})
    assert (left.first_yields, left.second_yields) == (Yield.ALWAYS, Yield.NEVER)
    assert conflict(c, {2: PROTECTED, 6: PROTECTED, 4: RED, 8: RED}) is None


def test_a_left_arrow_of_its_own_yields_only_when_permissive() -> None:
    c = crossings(junction(south_left=to(17, 1)))
    assert {x.first_yields for x in c if set(x.groups) == {1, 6}} == {Yield.WHEN_PERMISSIVE}
    found = conflict(c, {1: PROTECTED, 2: PROTECTED, 6: PROTECTED, 4: RED, 8: RED})
    assert found is not None and set(found.groups) == {1, 6}
    assert conflict(c, {1: PERMISSIVE, 2: PROTECTED, 6: PROTECTED, 4: RED, 8: RED}) is None


def test_a_movement_the_map_marks_as_yielding_never_conflicts() -> None:
    for marked in (
        junction(west_through=to(13, 8, AllowedManeuvers.YIELD_ALWAYS_REQUIRED)),
        junction(west_maneuvers=AllowedManeuvers.STRAIGHT | AllowedManeuvers.CAUTION),
    ):
        c = crossings(marked)
        assert conflict(c, {2: RED, 8: PERMISSIVE, 4: PROTECTED, 6: RED}) is None
        # what it yields to is still checked against others
        found = conflict(c, {2: PROTECTED, 8: RED, 4: PROTECTED, 6: RED})
        assert found is not None and set(found.groups) == {2, 4}


def test_a_lane_that_cannot_be_placed_is_left_out() -> None:
    broken = junction()
    no_ref = IntersectionGeometry(
        id=broken.id, revision=1, ref_lat_deg=None, ref_lon_deg=None, lanes=broken.lanes
    )
    assert movements(no_ref) == []


@pytest.mark.parametrize("remote", [8, None])
def test_a_connection_to_another_intersection_is_not_placed(remote: int | None) -> None:
    far = Connection(lane_id=13, signal_group=8, remote_intersection_id=remote)
    placed = {m.ingress_lane_id for m in movements(junction(west_through=far))}
    assert (7 in placed) is (remote is None)
