"""Canonical JSON details: undecoded open types, bad canonical input, later-edition
extension additions that a 2020 decoder must skip."""

from __future__ import annotations

from collections.abc import Callable
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import asn1tools
import pytest

from rlrws.j2735.canonical import from_canonical, to_canonical
from rlrws.j2735.codec import decode_frame, encode_frame
from rlrws.j2735.errors import EncodeError
from rlrws.j2735.examples import rig_bsm, rig_spat
from rlrws.j2735.frame import decode_raw, encode_raw, split_frame
from rlrws.j2735.messages import Bsm, PartII
from rlrws.j2735.schema import SCHEMA_PATH, encode_type

SPAT = rig_spat(datetime(2026, 12, 14, 21, 30, tzinfo=UTC))

#: A later edition: SPAT and MessageFrame with extension additions this codec does not know.
LATER_EDITION = """
Later DEFINITIONS AUTOMATIC TAGS ::= BEGIN
IMPORTS MinuteOfTheYear, DescriptiveName, IntersectionStateList, RegionalExtensionList,
        DSRCmsgID, OpenTypeValue FROM RLRWS-J2735;
SPAT-Later ::= SEQUENCE {
   timeStamp      MinuteOfTheYear OPTIONAL,
   name           DescriptiveName OPTIONAL,
   intersections  IntersectionStateList,
   regional       RegionalExtensionList OPTIONAL,
   ...,
   futureCount    INTEGER (0..1000),
   futureNote     IA5String (SIZE(1..20)) OPTIONAL
}
MessageFrame-Later ::= SEQUENCE {
   messageId  DSRCmsgID,
   value      OpenTypeValue,
   ...,
   futureTrailer OCTET STRING (SIZE(3))
}
END
"""


def test_extension_additions_of_a_later_edition_are_skipped(tmp_path: Path) -> None:
    later_file = tmp_path / "later.asn"
    later_file.write_text(LATER_EDITION)
    later = asn1tools.compile_files([str(SCHEMA_PATH), str(later_file)], "uper")
    _, inner = split_frame(encode_frame(SPAT))
    value = later.decode("SPAT-Later", inner)
    value.update(futureCount=999, futureNote="from 2030")
    inner_later = later.encode("SPAT-Later", value)
    frame = later.encode(
        "MessageFrame-Later",
        {"messageId": 19, "value": inner_later, "futureTrailer": b"abc"},
    )
    assert decode_frame(bytes(frame)) == SPAT


def test_part_ii_vehicle_safety_is_decoded_and_others_stay_hex() -> None:
    prediction = {"pathPrediction": {"radiusOfCurve": 32767, "confidence": 200}}
    safety = encode_type("VehicleSafetyExtensions", prediction)
    bsm = Bsm(rig_bsm().core, [PartII(0, safety), PartII(2, b"\x01\x02"), PartII(9, b"\xff")])
    canonical = to_canonical(decode_raw(encode_frame(bsm)))
    part_ii = canonical["value"]["BasicSafetyMessage"]["partII"]
    assert part_ii == [
        {"partII-Id": 0, "partII-Value": {"VehicleSafetyExtensions": prediction}},
        {"partII-Id": 2, "partII-Value": {"SupplementalVehicleExtensions": "0102"}},
        {"partII-Id": 9, "partII-Value": {"undecoded": "ff"}},
    ]
    raw = from_canonical(canonical)
    assert encode_raw(raw.message_id, raw.value) == encode_frame(bsm)


def test_unmodelled_part_ii_content_is_refused_with_a_clear_error() -> None:
    bsm = Bsm(rig_bsm().core, [PartII(2, b"\x01")])
    canonical = to_canonical(decode_raw(encode_frame(bsm)))
    canonical["value"]["BasicSafetyMessage"]["partII"][0]["partII-Value"] = {
        "SupplementalVehicleExtensions": {"classification": 0}
    }
    with pytest.raises(EncodeError, match="SupplementalVehicleExtensions: content not modelled"):
        from_canonical(canonical)


@pytest.mark.parametrize(
    ("mutate", "field"),
    [
        (lambda o: o["value"]["SPAT"].update(colour="red"), "SPAT"),
        (lambda o: o["value"]["SPAT"]["intersections"][0].update(status=7), "status"),
        (lambda o: o.update(messageId=31), "MessageFrame.messageId"),
        (lambda o: o["value"]["SPAT"]["intersections"][0]["id"].update(id="x"), "id.id"),
    ],
)
def test_bad_canonical_json_names_the_field(
    mutate: Callable[[dict[str, Any]], None], field: str
) -> None:
    canonical = to_canonical(decode_raw(encode_frame(SPAT)))
    mutate(canonical)
    with pytest.raises(EncodeError, match=field):
        from_canonical(canonical)
