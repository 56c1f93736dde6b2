"""The JSON Schema of the canonical JSON, made from the ASN.1 types: what `to_canonical` writes
of a SPaT, a MapData and a BSM with its Part II is valid; a mandatory member left out, a null,
an unknown member, two alternatives of a CHOICE, a value outside its range or a messageId
that does not name the message is refused."""

from __future__ import annotations

import copy
from datetime import UTC, datetime
from typing import Any

import jsonschema
import pytest

from rlrws.j2735.canonical import to_canonical
from rlrws.j2735.canonical_schema import frame_schema
from rlrws.j2735.codec import encode_frame
from rlrws.j2735.examples import four_leg_map, rig_bsm, rig_spat
from rlrws.j2735.frame import decode_raw
from rlrws.j2735.messages import Bsm, PartII
from rlrws.j2735.schema import encode_type

SAFETY = {"pathPrediction": {"radiusOfCurve": 32767, "confidence": 200}}


def _canonical(message: Any) -> dict[str, Any]:
    return to_canonical(decode_raw(encode_frame(message)))


def _bsm() -> dict[str, Any]:
    safety = encode_type("VehicleSafetyExtensions", SAFETY)
    parts = [PartII(0, safety), PartII(2, b"\x01\x02"), PartII(9, b"\xff")]
    return _canonical(Bsm(rig_bsm().core, parts))


def _errors(body: dict[str, Any]) -> list[str]:
    return [e.message for e in jsonschema.Draft202012Validator(frame_schema()).iter_errors(body)]


def test_the_schema_is_json_schema() -> None:
    jsonschema.Draft202012Validator.check_schema(frame_schema())


@pytest.mark.parametrize(
    "message",
    [rig_spat(datetime(2026, 6, 15, 14, 30, tzinfo=UTC)), four_leg_map(), rig_bsm()],
    ids=["spat", "map", "bsm"],
)
def test_what_to_canonical_writes_is_valid(message: Any) -> None:
    assert _errors(_canonical(message)) == []


def test_a_bsm_s_part_ii_decoded_and_hex_is_valid() -> None:
    assert _errors(_bsm()) == []


def _changed(path: list[Any], value: Any = ..., *, delete: bool = False) -> dict[str, Any]:
    body = copy.deepcopy(_bsm())
    node: Any = body
    for step in path[:-1]:
        node = node[step]
    if delete:
        del node[path[-1]]
    else:
        node[path[-1]] = value
    return body


CORE = ["value", "BasicSafetyMessage", "coreData"]


@pytest.mark.parametrize(
    "body",
    [
        _changed([*CORE, "msgCnt"], delete=True),  # mandatory
        _changed([*CORE, "speed"], None),  # null
        _changed([*CORE, "lat"], 900_000_002),  # outside (-900000000..900000001)
        _changed([*CORE, "nickname"], 1),  # no such member
        _changed([*CORE, "transmission"], "warpDrive"),  # no such identifier
        _changed([*CORE, "brakes", "wheelBrakes"], "10201"),  # a BIT STRING of 0/1
        _changed([*CORE, "id"], "ABCDEF0"),  # lowercase hex of whole bytes
        _changed(["messageId"], 19),  # SPAT's id, a BSM's value
        _changed(["value", "SPAT"], {}),  # two messages
        _changed(["value", "BasicSafetyMessage", "partII", 0, "partII-Value", "x"], "00"),
    ],
    ids=[
        "missing",
        "null",
        "range",
        "unknown",
        "enum",
        "bits",
        "hex",
        "id",
        "two messages",
        "two open types",
    ],
)
def test_a_frame_that_to_canonical_would_not_write_is_refused(body: dict[str, Any]) -> None:
    assert _errors(body)
