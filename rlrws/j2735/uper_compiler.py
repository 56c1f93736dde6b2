"""asn1tools' UPER compiler, completed where real J2735 traffic needs it.

asn1tools (0.169) raises NotImplementedError for a BIT STRING whose size lies outside the
root of an extensible size constraint. J2735 has three such types: LaneAttributes-Vehicle
SIZE(8, ...), VehicleEventFlags SIZE(13, ...) (the 2020 edition's 14th flag, eventJackKnife,
is sent that way) and ExteriorLights SIZE(9, ...). Deployed MAP senders use it, and one such
lane would lose the whole MAP, so this module compiles the same types with that case done as
X.691 16.6 says. It also makes the one other NotImplementedError a J2735 decode can reach (a
SEQUENCE extension bitmap longer than 64) an asn1tools DecodeError, so that the error names
the member path like every other decoding failure.

The changed behaviour lives in subclasses of asn1tools' own types; the compiled objects are
re-classed after asn1tools built them, so everything it set on them (size, named bits, tags,
members) stays as it made it.
"""

from __future__ import annotations

from typing import Any

from asn1tools.codecs import DecodeError as Asn1DecodeError
from asn1tools.codecs import constraints_checker, per, type_checker, uper
from asn1tools.compiler import Specification


class ExtensibleBitString(uper.BitString):
    """A BIT STRING with an extensible size constraint (X.691 16.6).

    One bit says whether the size lies outside the root. If it does not, the bits follow as
    for the root alone; if it does, an unconstrained length determinant (the number of bits)
    and the bits follow. Trailing 0 bits of a named-bit string are removed down to the
    root's lower bound (X.691 16.3) when the value fits the root; a value longer than the
    root is sent with all its bits, so a decoded frame re-encodes to its own bytes.
    """

    def encode(self, data: tuple[bytes, int], encoder: Any) -> None:
        value, n_bits = data
        if self.has_named_bits and n_bits <= self.maximum:
            value, n_bits = self.rstrip_zeros(value, n_bits)
        if self.minimum <= n_bits <= self.maximum:
            super().encode((value, n_bits), encoder)  # writes the 0 bit, then the root form
            return
        encoder.append_bit(1)
        self.encode_unbound(value, n_bits, encoder)

    def decode(self, decoder: Any) -> tuple[bytes, int]:
        if decoder.read_bit():
            result: tuple[bytes, int] = self.decode_unbound(decoder)
            return result
        n_bits = self.minimum
        if self.minimum != self.maximum:
            n_bits += decoder.read_non_negative_binary_integer(self.number_of_bits)
        return (decoder.read_bits(n_bits), n_bits)


class ExtensibleSequence(per.Sequence):
    """A SEQUENCE with an extension marker whose unsupported extension bitmaps (asn1tools
    reads at most 64 additions) fail as a DecodeError that its parents add their names to."""

    def decode_additions(self, decoder: Any) -> dict[str, Any]:
        try:
            additions: dict[str, Any] = super().decode_additions(decoder)
        except NotImplementedError as exc:
            raise Asn1DecodeError(f"unsupported extension additions: {exc}") from exc
        return additions


class Compiler(uper.Compiler):
    """asn1tools' UPER compiler, with the two types above in place of its own."""

    def compile_type(self, name: str, type_descriptor: dict[str, Any], module_name: str) -> Any:
        compiled = super().compile_type(name, type_descriptor, module_name)
        if (
            type(compiled) is uper.BitString
            and compiled.has_extension_marker
            and compiled.maximum is not None  # a bounded root: SIZE(n, ...) or SIZE(n..m, ...)
        ):
            compiled.__class__ = ExtensibleBitString
        elif type(compiled) is per.Sequence and compiled.additions is not None:
            compiled.__class__ = ExtensibleSequence
        return compiled


def compile_dict(parsed: dict[str, Any]) -> Specification:
    """What `asn1tools.compile_dict(parsed, "uper")` returns, compiled with `Compiler`."""
    return Specification(
        Compiler(parsed, False).process(),
        uper.decode_full_length,
        type_checker.compile_dict(parsed, False),
        constraints_checker.compile_dict(parsed, False),
    )
