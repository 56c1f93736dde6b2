"""J2735's extensible BIT STRINGs sent outside their root size: LaneAttributes-Vehicle in a
MAP (as deployed senders do), VehicleEventFlags with the 2020 edition's eventJackKnife."""

from __future__ import annotations

import dataclasses

import pytest

from rlrws.j2735.canonical import from_canonical, to_canonical
from rlrws.j2735.codec import decode_frame, encode_frame
from rlrws.j2735.errors import DecodeError
from rlrws.j2735.examples import four_leg_map, rig_bsm
from rlrws.j2735.frame import decode_raw, encode_raw, split_frame
from rlrws.j2735.messages import MapData
from rlrws.j2735.schema import decode_type


def map_with_last_lane(**changes: object) -> MapData:
    base = four_leg_map()
    geometry = base.intersections[0]
    lane = dataclasses.replace(geometry.lanes[-1], **changes)
    lanes = [*geometry.lanes[:-1], lane]
    return dataclasses.replace(base, intersections=[dataclasses.replace(geometry, lanes=lanes)])


def vehicle_attributes(data: bytes) -> list[str]:
    lanes = to_canonical(decode_raw(data))["value"]["MapData"]["intersections"][0]["laneSet"]
    return [lane["laneAttributes"]["laneType"]["vehicle"] for lane in lanes]


def test_vehicle_attributes_in_16_bits_decode_and_reencode_to_the_same_bytes() -> None:
    # A sender that writes LaneAttributes-Vehicle like the other, 16-bit, lane types.
    sent = map_with_last_lane(lane_type_bits=0b1000_0001, lane_type_n_bits=16)
    data = encode_frame(sent)
    assert vehicle_attributes(data)[-1] == "1000000100000000"
    assert vehicle_attributes(data)[0] == "00000000"  # the other lanes: root size
    decoded = decode_frame(data)
    assert decoded == sent
    assert encode_frame(decoded) == data
    raw = from_canonical(to_canonical(decode_raw(data)))
    assert encode_raw(raw.message_id, raw.value) == data


def test_flags_past_the_root_need_no_bit_count() -> None:
    sent = map_with_last_lane(lane_type_bits=1 << 9)  # a flag of a later edition
    data = encode_frame(sent)
    assert vehicle_attributes(data)[-1] == "0000000001"
    assert decode_frame(data) == sent


def test_bsm_event_flags_with_event_jack_knife() -> None:
    canonical = to_canonical(decode_raw(encode_frame(rig_bsm())))
    events = "00000000000001"  # 14 bits: 13 in the root, bit 13 eventJackKnife (2020)
    part_ii = {"partII-Id": 0, "partII-Value": {"VehicleSafetyExtensions": {"events": events}}}
    canonical["value"]["BasicSafetyMessage"]["partII"] = [part_ii]
    raw = from_canonical(canonical)
    data = encode_raw(raw.message_id, raw.value)
    assert to_canonical(decode_raw(data)) == canonical
    assert decode_frame(data).part_ii[0].content == raw.value["partII"][0]["partII-Value"]


def test_cut_extended_attributes_are_a_decode_error_naming_the_field() -> None:
    data = encode_frame(map_with_last_lane(lane_type_bits=1, lane_type_n_bits=2000))
    _, inner = split_frame(data)
    cut = inner.index(bytes(200)) + 100  # inside the 2000 bits
    with pytest.raises(DecodeError) as info:
        decode_type("MapData", inner[:cut])
    assert info.value.field == "MapData.intersections.laneSet.laneAttributes.laneType.vehicle"
    assert "out of data" in info.value.reason
