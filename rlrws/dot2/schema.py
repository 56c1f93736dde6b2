"""The IEEE 1609.2 ASN.1 modules compiled once per process for COER, as deployed.

The modules (`asn/`, see `asn/PROVENANCE.md`) are used as published. asn1tools does not
compile the information object class fields they use for their extension points (the
`Extension{}` of header and certificate extensions, `CERT-EXT-TYPE.&App` and the like). An
open type is encoded in OER as a length determinant followed by the encoding of its value,
which is exactly how an unconstrained OCTET STRING is encoded; so each open-type class field
is compiled as OCTET STRING and each value field as the type the class gives it. The bytes on
the wire are those of the standard; an extension's content is left as its encoded octets.
"""

from __future__ import annotations

import functools
from pathlib import Path
from typing import Any

import asn1tools
from asn1tools.codecs import oer

from rlrws.common.asn1_cache import parsed_modules

ASN_DIR = Path(__file__).with_name("asn")
MODULE_FILES = (
    ASN_DIR / "Ieee1609Dot2BaseTypes.asn",
    ASN_DIR / "Ieee1609Dot2.asn",
    ASN_DIR / "EtsiTs103097ExtensionModule.asn",
)


class Dot2Error(Exception):
    """A 1609.2 structure that does not decode or encode; `reason` says why."""

    def __init__(self, type_name: str, reason: str) -> None:
        super().__init__(f"{type_name}: {reason}")
        self.type_name = type_name
        self.reason = reason


@functools.cache
def spec() -> Any:
    """The compiled COER specification (compiled on first use, then shared)."""
    parsed = parsed_modules("ieee1609dot2", MODULE_FILES)
    _resolve_class_fields(parsed)
    return asn1tools.compile_dict(parsed, "oer")


def _resolve_class_fields(parsed: dict[str, Any]) -> None:
    """Replace each `CLASS.&field` member type by OCTET STRING (an open type) or by the
    field's own type (a value field), in place."""
    fields = {
        f"{name}.{member['name']}": member["type"]
        for module in parsed.values()
        for name, cls in module.get("object-classes", {}).items()
        for member in cls["members"]
    }

    def walk(node: Any) -> None:
        if isinstance(node, dict):
            kind = node.get("type")
            if isinstance(kind, str) and kind in fields:
                node.pop("table", None)
                node["type"] = "OCTET STRING" if fields[kind] == "OpenType" else fields[kind]
            for value in node.values():
                walk(value)
        elif isinstance(node, list):
            for value in node:
                walk(value)

    for module in parsed.values():
        walk(module.get("types", {}))


def decode(type_name: str, data: bytes) -> Any:
    """Decode one COER value of `type_name`; any failure becomes a Dot2Error.

    Constraints are not checked again after decoding: OER's fixed-size fields are read at
    their size, and asn1tools fills a DEFAULT BIT STRING (EndEntityType {app}) with fewer
    bits than its SIZE, which its own check then refuses."""
    try:
        return spec().decode(type_name, bytes(data))
    except Exception as exc:  # asn1tools raises many kinds; a receiver must see one
        raise Dot2Error(type_name, f"{type(exc).__name__}: {exc}") from exc


def encoded_length(type_name: str, data: bytes) -> int:
    """How many bytes at the start of `data` one value of `type_name` takes (asn1tools' OER
    codec has no decode_with_length: its decoder is run on the type and asked how far it
    read). A signature is checked over exactly the bytes received, never a re-encoding."""
    decoder = oer.Decoder(bytearray(data))
    try:
        spec().types[type_name]._type.decode(decoder)
    except Exception as exc:
        raise Dot2Error(type_name, f"{type(exc).__name__}: {exc}") from exc
    return int(decoder.number_of_read_bits()) // 8


def encode(type_name: str, value: Any) -> bytes:
    """Encode one value of `type_name` as COER; any failure becomes a Dot2Error."""
    try:
        return bytes(spec().encode(type_name, value, check_constraints=True))
    except Exception as exc:
        raise Dot2Error(type_name, f"{type(exc).__name__}: {exc}") from exc
