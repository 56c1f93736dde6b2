"""The JSON Schema of the canonical JSON form (`rlrws.j2735.canonical`), made from the ASN.1.

`frame_schema` walks the compiled asn1tools type tree as `to_canonical` does, so the schema
says what the conversion writes and nothing else: a SEQUENCE is an object whose mandatory
root members are `required`, a SEQUENCE OF an array, a CHOICE an object of exactly one
alternative, a BIT STRING a string of 0/1, an OCTET STRING lowercase hex, an ENUMERATED one of
its identifiers, an INTEGER an integer within its root range (an extensible one unbounded), an
open type {TypeName: value}: the content decoded where the codec models it (BSM Part II
VehicleSafetyExtensions), hex otherwise. An extension the schema does not know is
`unknownExtension` (null for a CHOICE's, the identifier for an ENUMERATED's), as
`to_canonical` writes it.
"""

from __future__ import annotations

from functools import cache
from typing import Any

from asn1tools.codecs import per, uper

from rlrws.j2735.canonical import (
    DECODED_PART_II,
    OPEN_TYPE_MEMBERS,
    PART_II_NAMES,
    UNDECODED,
    UNKNOWN_EXTENSION,
)
from rlrws.j2735.schema import MESSAGE_TYPES, spec

_HEX = {"type": "string", "pattern": "^([0-9a-f]{2})*$"}


@cache
def frame_schema() -> dict[str, Any]:
    """The canonical JSON of a MessageFrame of the decoded messages (`MESSAGE_TYPES`): its
    `messageId` and the one message its `value` names, the two agreeing."""
    types = spec().types
    return {
        "type": "object",
        "properties": {
            "messageId": {"type": "integer", "enum": sorted(MESSAGE_TYPES)},
            "value": {
                "type": "object",
                "properties": {
                    name: _schema(types[name].type, ()) for name in MESSAGE_TYPES.values()
                },
                "additionalProperties": False,
                "minProperties": 1,
                "maxProperties": 1,
            },
        },
        "required": ["messageId", "value"],
        "additionalProperties": False,
        "anyOf": [  # not oneOf, which Foxglove's parser refuses in a property
            {"properties": {"messageId": {"const": mid}, "value": {"required": [name]}}}
            for mid, name in sorted(MESSAGE_TYPES.items())
        ],
    }


def _schema(type_: Any, stack: tuple[int, ...]) -> dict[str, Any]:
    if id(type_) in stack:
        raise ValueError(f"recursive ASN.1 type {type_.type_name}: no JSON Schema inlines it")
    inner = (*stack, id(type_))
    if isinstance(type_, per.Sequence):
        return _sequence(type_, inner)
    if isinstance(type_, uper.SequenceOf):
        return {"type": "array", "items": _schema(type_.element_type, inner)}
    if isinstance(type_, per.Choice):
        return _choice(type_, inner)
    if isinstance(type_, uper.BitString):
        return {"type": "string", "pattern": "^[01]*$"}
    if isinstance(type_, uper.OctetString):
        return dict(_HEX)
    if isinstance(type_, per.Enumerated):
        names = list(type_.root_data_to_index)
        if type_.additions_data_to_index is not None:
            names += [*type_.additions_data_to_index, UNKNOWN_EXTENSION]
        return {"type": "string", "enum": names}
    if isinstance(type_, per.Boolean):
        return {"type": "boolean"}
    if isinstance(type_, per.Integer | uper.Integer):
        return _integer(type_)
    if isinstance(type_, per.Null):
        return {"type": "null"}
    return {"type": "string"}  # the character strings (IA5String, UTF8String, ...)


def _integer(type_: Any) -> dict[str, Any]:
    out: dict[str, Any] = {"type": "integer"}
    if not type_.has_extension_marker:  # an extensible one may be outside its root range
        if type_.minimum is not None:
            out["minimum"] = type_.minimum
        if type_.maximum is not None:
            out["maximum"] = type_.maximum
    return out


def _sequence(type_: Any, stack: tuple[int, ...]) -> dict[str, Any]:
    properties: dict[str, Any] = {}
    required = []
    for member in type_.root_members:
        properties[member.name] = _member(member, stack)
        if not member.optional and member.default is None:
            required.append(member.name)
    for member in type_.additions or []:
        properties[member.name] = _member(member, stack)
    out: dict[str, Any] = {
        "type": "object",
        "properties": properties,
        "additionalProperties": False,
    }
    if required:
        out["required"] = required
    return out


def _member(member: Any, stack: tuple[int, ...]) -> dict[str, Any]:
    if member.name not in OPEN_TYPE_MEMBERS:
        return _schema(member, stack)
    names = [*PART_II_NAMES.values(), UNDECODED] if member.name == "partII-Value" else [UNDECODED]
    types = spec().types
    return {
        "type": "object",
        "properties": {
            name: _schema(types[name].type, stack) if name in DECODED_PART_II else dict(_HEX)
            for name in names
        },
        "additionalProperties": False,
        "minProperties": 1,
        "maxProperties": 1,
    }


def _choice(type_: Any, stack: tuple[int, ...]) -> dict[str, Any]:
    members = [*type_.root_index_to_member.values()]
    members += [*(type_.additions_index_to_member or {}).values()]
    properties = {m.name: _schema(m, stack) for m in members}
    if type_.additions_index_to_member is not None:
        properties[UNKNOWN_EXTENSION] = {"type": "null"}
    return {
        "type": "object",
        "properties": properties,
        "additionalProperties": False,
        "minProperties": 1,
        "maxProperties": 1,
    }
