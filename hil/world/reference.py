"""The world's fixed layout: the geo-reference point, the legs, and their signal groups.

The plain network files in this folder are the source of the geometry; these constants name
what code needs to find in them (edge ids, signal group numbers). Tests check both agree.
"""

from __future__ import annotations

from dataclasses import dataclass

NETWORK_ID = "csah18-csah21"
"""The only network: the paper's CSAH 18 / CSAH 21 / Southbridge Blvd site, simplified."""

REF_LAT_DEG = 44.7474
REF_LON_DEG = -93.3988
"""Approximate position of the junction centre (near Savage / Prior Lake, MN; not surveyed)."""

INTERSECTION_ID = 1821
"""J2735 IntersectionReferenceID.id the RSU uses for this junction (an arbitrary choice)."""

TLS_ID = "C"
JUNCTION_ID = "C"


@dataclass(frozen=True, slots=True)
class Leg:
    """One leg of the junction: the edge into it, the edge out of it on the same leg, the
    opposite leg (where through traffic leaves), the signal group of its ingress lanes and its
    J2735 approach id."""

    name: str
    ingress_edge: str
    egress_edge: str
    opposite: str
    signal_group: int
    approach_id: int


LEGS: dict[str, Leg] = {
    "south": Leg("south", "S2C", "C2S", "north", signal_group=2, approach_id=1),
    "east": Leg("east", "E2C", "C2E", "west", signal_group=4, approach_id=2),
    "north": Leg("north", "N2C", "C2N", "south", signal_group=6, approach_id=3),
    "west": Leg("west", "W2C", "C2W", "east", signal_group=8, approach_id=4),
}
"""Signal groups follow the NEMA habit: 2/6 the main road (CSAH 21), 4/8 the cross road."""


def through_route(leg: Leg) -> tuple[str, str]:
    """Edges of the straight-through route entering at `leg`."""
    return (leg.ingress_edge, LEGS[leg.opposite].egress_edge)


EGO_LEG = LEGS["south"]
"""The ego always approaches from the south, northbound on CSAH 21 (signal group 2)."""
EGO_ROUTE = through_route(EGO_LEG)
