"""The intersection a SPaT or MAP frame names, peeked from its bits, is the one it decodes to."""

from __future__ import annotations

import dataclasses
import itertools
from datetime import UTC, datetime

import pytest

from rlrws.j2735 import IntersectionRef, decode_frame, encode_frame
from rlrws.j2735.examples import four_leg_map, rig_bsm, rig_spat
from rlrws.j2735.peek import peek_intersection

UTC_NOW = datetime(2026, 6, 15, 14, 30, tzinfo=UTC)
NAMES = (None, "x", "CSAH 21 at CSAH 18 / Southbridge Blvd, controller 4411".ljust(63, "."))
"""No name, the shortest and the longest DescriptiveName (its length field at both ends)."""


@pytest.mark.parametrize(
    ("region", "top_name", "name", "top_time"),
    list(itertools.product((None, 0, 65535), NAMES, NAMES, (None, 527040))),
)
def test_a_spats_first_intersection_is_peeked(
    region: int | None, top_name: str | None, name: str | None, top_time: int | None
) -> None:
    spat = rig_spat(UTC_NOW)
    (state,) = spat.intersections
    second = dataclasses.replace(state, id=7, region=3)
    state = dataclasses.replace(state, id=65535, region=region, name=name)
    spat = dataclasses.replace(
        spat, intersections=[state, second], name=top_name, timestamp_moy=top_time
    )
    frame = encode_frame(spat)
    assert decode_frame(frame) == spat
    assert peek_intersection(frame) == (2, IntersectionRef(region, 65535))


@pytest.mark.parametrize(
    ("region", "name", "top_time", "layer_type", "layer_id"),
    list(
        itertools.product(
            (None, 0, 4321), NAMES, (None, 12345), (None, "intersectionData"), (None, 100)
        )
    ),
)
def test_a_maps_first_intersection_is_peeked(
    region: int | None,
    name: str | None,
    top_time: int | None,
    layer_type: str | None,
    layer_id: int | None,
) -> None:
    m = four_leg_map()
    (inter,) = m.intersections
    inter = dataclasses.replace(inter, id=1821, region=region, name=name)
    m = dataclasses.replace(
        m,
        intersections=[inter],
        msg_issue_revision=127,
        timestamp_moy=top_time,
        layer_type=layer_type,
        layer_id=layer_id,
    )
    frame = encode_frame(m)
    assert decode_frame(frame) == m
    assert peek_intersection(frame) == (1, IntersectionRef(region, 1821))


def test_other_messages_and_short_or_empty_frames_peek_nothing() -> None:
    assert peek_intersection(encode_frame(rig_bsm())) is None
    no_intersections = dataclasses.replace(four_leg_map(), intersections=[])
    assert peek_intersection(encode_frame(no_intersections)) is None
    spat = encode_frame(rig_spat(UTC_NOW))
    for cut in range(len(spat) // 2):  # cut anywhere before the id: nothing, never an error
        head = spat[:cut]
        assert peek_intersection(head) in (None, peek_intersection(spat))
    assert peek_intersection(b"") is None
