"""Extensible BIT STRINGs (X.691 16.6) and unsupported extensions in the completed compiler.

The expected encodings are written out bit by bit from X.691: one extension bit; in the root
the size as a constrained number (none for a fixed size) and the bits; outside it an 8-bit
length determinant (16 bits from 128 on, fragments from 16384 on) and the bits.
"""

from __future__ import annotations

import asn1tools
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rlrws.j2735.uper_compiler import compile_dict

MODULE = """
Test DEFINITIONS AUTOMATIC TAGS ::= BEGIN
Fixed ::= BIT STRING (SIZE(8, ...))
Named ::= BIT STRING { a(0), b(1), c(2) } (SIZE(8, ...))
Ranged ::= BIT STRING (SIZE(2..4, ...))
Outer ::= SEQUENCE { inner Inner, flags Fixed }
Inner ::= SEQUENCE { a BOOLEAN, ... }
END
"""
SPEC = compile_dict(asn1tools.parse_string(MODULE))


def bits(text: str) -> tuple[bytes, int]:
    """('0101...' -> asn1tools' (bytes, number of bits))."""
    padded = text + "0" * (-len(text) % 8)
    return (int(padded, 2).to_bytes(len(padded) // 8, "big") if text else b"", len(text))


def wire(text: str) -> bytes:
    """A bit sequence as UPER sends it: padded with 0 bits to whole bytes."""
    return bits(text.replace(" ", ""))[0]


@pytest.mark.parametrize(
    ("type_name", "value", "encoded"),
    [
        ("Fixed", "10100101", "0 10100101"),  # root: no length, 8 bits
        ("Fixed", "1111111111", "1 00001010 1111111111"),  # 10 bits: extension, length 10
        ("Fixed", "101", "1 00000011 101"),  # below the root is outside it too
        ("Fixed", "", "1 00000000"),
        ("Ranged", "101", "0 01 101"),  # root: size 3 as 3 - 2 in 2 bits
        ("Ranged", "10101", "1 00000101 10101"),
        # named bits beyond the root are sent as given, trailing 0 bits included
        ("Named", "1000000000000000", "1 00010000 1000000000000000"),
    ],
)
def test_encoding_follows_x691(type_name: str, value: str, encoded: str) -> None:
    assert SPEC.encode(type_name, bits(value)) == wire(encoded)
    assert SPEC.decode(type_name, wire(encoded)) == bits(value)


@pytest.mark.parametrize("value", ["1", "101", "10100000"])
def test_named_bits_within_the_root_size_are_padded_to_it(value: str) -> None:
    # X.691 16.3: trailing 0 bits are removed, then added back up to the lower bound 8.
    assert SPEC.encode("Named", bits(value)) == wire("0 " + value.ljust(8, "0"))


def test_a_fragmented_length_from_16k_bits_on() -> None:
    value = "110" * 6667  # 20001 bits: one fragment of 16384 bits, then a length of 3617
    encoded = "1 11000001" + value[:16384] + " 10001110 00100001" + value[16384:]
    assert SPEC.encode("Fixed", bits(value)) == wire(encoded)
    assert SPEC.decode("Fixed", wire(encoded)) == bits(value)


@settings(max_examples=200, deadline=None)
@given(st.text("01", max_size=300))
def test_any_size_round_trips(value: str) -> None:
    assert SPEC.decode("Fixed", SPEC.encode("Fixed", bits(value))) == bits(value)


def test_a_short_extension_is_a_decode_error_naming_the_member() -> None:
    # Outer: inner (ext bit 0, a), then flags: extension bit 1, length 200, bits missing.
    with pytest.raises(asn1tools.DecodeError) as info:
        SPEC.decode("Outer", wire("0 1 1 11001000 1010"))
    assert info.value.location_str == "Outer.flags"


def test_too_many_extension_additions_is_a_decode_error_naming_the_member() -> None:
    # Inner with its extension bit set and a bitmap length asn1tools cannot read (> 64).
    with pytest.raises(asn1tools.DecodeError) as info:
        SPEC.decode("Outer", wire("1 0 11 0000000 0000000000000000"))
    assert info.value.location_str == "Outer.inner"
    assert "unsupported extension additions" in info.value.message
