"""The canonical JSON form of a MessageFrame (see shared/interop/j2735/README.md).

SEQUENCE -> object (absent OPTIONAL members absent); SEQUENCE OF -> array; CHOICE ->
{"alternative": value}; BIT STRING -> string of 0/1; OCTET STRING -> lowercase hex;
ENUMERATED -> identifier; open types -> {"TypeName": value}.

The conversion walks the compiled asn1tools type tree, so it follows the schema exactly and
needs no per-message code. BSM Part II VehicleSafetyExtensions (path history and prediction)
is decoded; the open types this project does not model (the other Part II contents, regional
extensions) stay undecoded: {"TypeName": "<hex of the inner encoding>"}, with
"undecoded" as the name where the standard's id does not name one. Encoding accepts that same
form back, so a decoded frame re-encodes to its own bytes.
"""

from __future__ import annotations

from typing import Any

from asn1tools.codecs import per, uper

from rlrws.j2735.errors import EncodeError
from rlrws.j2735.frame import RawMessage
from rlrws.j2735.schema import MESSAGE_TYPES, decode_type, encode_type, spec

#: Names of BSM Part II contents by partII-Id (J2735 BSMpartIIExtension).
PART_II_NAMES: dict[int, str] = {
    0: "VehicleSafetyExtensions",
    1: "SpecialVehicleExtensions",
    2: "SupplementalVehicleExtensions",
}
UNDECODED = "undecoded"
#: Name given to an extension addition of a later edition that this schema does not know.
UNKNOWN_EXTENSION = "unknownExtension"
OPEN_TYPE_MEMBERS = frozenset({"partII-Value", "regExtValue"})
"""The open types: {TypeName: content}, decoded where the codec models the type."""
#: Part II contents this schema models: decoded into the canonical form, encoded back.
DECODED_PART_II = frozenset({"VehicleSafetyExtensions"})


def to_canonical(raw: RawMessage) -> dict[str, Any]:
    """The canonical JSON object of a decoded frame (DecodeError if the content of a decoded
    open type, a VehicleSafetyExtensions, is corrupt)."""
    type_ = spec().types[raw.type_name].type
    return {"messageId": raw.message_id, "value": {raw.type_name: _out(type_, raw.value)}}


def from_canonical(obj: Any) -> RawMessage:
    """Parse a canonical JSON MessageFrame back into asn1tools values (EncodeError if bad)."""
    if not isinstance(obj, dict) or set(obj) != {"messageId", "value"}:
        raise EncodeError("MessageFrame", 'expected an object {"messageId": .., "value": ..}')
    message_id = obj["messageId"]
    type_name = MESSAGE_TYPES.get(message_id) if isinstance(message_id, int) else None
    if type_name is None:
        raise EncodeError("MessageFrame.messageId", f"{message_id!r} is not a supported message")
    wrapped = obj["value"]
    if not isinstance(wrapped, dict) or list(wrapped) != [type_name]:
        raise EncodeError("MessageFrame.value", f'expected {{"{type_name}": {{..}}}}')
    type_ = spec().types[type_name].type
    return RawMessage(message_id, type_name, _in(type_, wrapped[type_name], type_name))


# --- asn1tools value -> canonical ---------------------------------------------------------


def _out(type_: Any, value: Any) -> Any:
    if isinstance(type_, per.Sequence):
        return _out_sequence(type_, value)
    if isinstance(type_, uper.SequenceOf):
        return [_out(type_.element_type, v) for v in value]
    if isinstance(type_, per.Choice):
        name, inner = value
        if name is None:
            return {UNKNOWN_EXTENSION: None}
        return {name: _out(_choice_member(type_, name), inner)}
    if isinstance(type_, uper.BitString):
        data, n_bits = value
        return format(int.from_bytes(data, "big"), f"0{len(data) * 8}b")[:n_bits] if data else ""
    if isinstance(type_, uper.OctetString):
        return bytes(value).hex()
    if isinstance(type_, per.Enumerated):
        return UNKNOWN_EXTENSION if value is None else value
    return value  # INTEGER, BOOLEAN, IA5String, NULL


def _out_sequence(type_: Any, value: dict[str, Any]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for member in list(type_.root_members) + list(type_.additions or []):
        if member.name not in value:
            continue
        v = value[member.name]
        if member.name in OPEN_TYPE_MEMBERS:
            name = _open_type_name(member.name, value)
            if name in DECODED_PART_II:
                content = _out(spec().types[name].type, decode_type(name, bytes(v)))
            else:
                content = bytes(v).hex()
            out[member.name] = {name: content}
        else:
            out[member.name] = _out(member, v)
    return out


def _open_type_name(member_name: str, parent: dict[str, Any]) -> str:
    if member_name == "partII-Value":
        return PART_II_NAMES.get(parent.get("partII-Id", -1), UNDECODED)
    return UNDECODED


# --- canonical -> asn1tools value ---------------------------------------------------------


def _in(type_: Any, obj: Any, path: str) -> Any:
    if isinstance(type_, per.Sequence):
        return _in_sequence(type_, obj, path)
    if isinstance(type_, uper.SequenceOf):
        _expect(isinstance(obj, list), path, "expected an array")
        return [_in(type_.element_type, v, f"{path}[{i}]") for i, v in enumerate(obj)]
    if isinstance(type_, per.Choice):
        _expect(isinstance(obj, dict) and len(obj) == 1, path, "expected {alternative: value}")
        ((name, inner),) = obj.items()
        member = _choice_member(type_, name)
        _expect(member is not None, path, f"no alternative {name!r}")
        return (name, _in(member, inner, f"{path}.{name}"))
    if isinstance(type_, uper.BitString):
        _expect(isinstance(obj, str) and set(obj) <= {"0", "1"}, path, "expected a 0/1 string")
        n_bits = len(obj)
        padded = obj + "0" * (-n_bits % 8)
        data = int(padded, 2).to_bytes(len(padded) // 8, "big") if padded else b""
        return (data, n_bits)
    if isinstance(type_, uper.OctetString):
        return _hex(obj, path)
    if isinstance(type_, per.Enumerated):
        _expect(isinstance(obj, str), path, "expected an enumeration identifier")
        return obj
    if isinstance(type_, per.Boolean):
        _expect(isinstance(obj, bool), path, "expected true or false")
        return obj
    if isinstance(type_, uper.Integer):
        _expect(isinstance(obj, int) and not isinstance(obj, bool), path, "expected an integer")
        return obj
    _expect(isinstance(obj, str), path, "expected a string")
    return obj


def _in_sequence(type_: Any, obj: Any, path: str) -> dict[str, Any]:
    _expect(isinstance(obj, dict), path, "expected an object")
    members = {m.name: m for m in list(type_.root_members) + list(type_.additions or [])}
    unknown = set(obj) - set(members)
    _expect(not unknown, path, f"unknown member(s) {sorted(unknown)}")
    out: dict[str, Any] = {}
    for name, v in obj.items():
        sub = f"{path}.{name}"
        if name in OPEN_TYPE_MEMBERS:
            _expect(isinstance(v, dict) and len(v) == 1, sub, "expected {TypeName: hex}")
            ((type_name, content),) = v.items()
            if isinstance(content, str):
                out[name] = _hex(content, f"{sub}.{type_name}")
                continue
            _expect(
                type_name in DECODED_PART_II and name == "partII-Value",
                f"{sub}.{type_name}",
                "content not modelled by this codec: give the encoded open type as hex",
            )
            type_ = spec().types[type_name].type
            out[name] = encode_type(type_name, _in(type_, content, f"{sub}.{type_name}"))
        else:
            out[name] = _in(members[name], v, sub)
    return out


def _choice_member(type_: Any, name: str) -> Any:
    for table in (type_.root_index_to_member, type_.additions_index_to_member or {}):
        for member in table.values():
            if member.name == name:
                return member
    return None


def _hex(obj: Any, path: str) -> bytes:
    _expect(isinstance(obj, str), path, "expected a hex string")
    try:
        return bytes.fromhex(obj)
    except ValueError:
        raise EncodeError(path, f"not a hex string: {obj[:40]!r}") from None


def _expect(ok: bool, path: str, reason: str) -> None:
    if not ok:
        raise EncodeError(path, reason)
