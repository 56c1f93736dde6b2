"""A lean constraint check for decoded values.

UPER packs a constrained value into just enough bits for its range, so a decoder can only
produce an out-of-range value where the range is not a power of two in size (TimeMark
0..36111 in 16 bits can read 65535; a SIZE(1..255) list can read 256 entries). This module
builds, once per type from the compiled asn1tools tree, a checker that visits only those
places. It does what asn1tools' own `check_constraints=True` does for decoding at a fraction
of the cost (the SPaT decode rate is a requirement); encoding keeps asn1tools' full check.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from asn1tools.codecs import per, uper

Checker = Callable[[Any], None]


class ConstraintViolation(Exception):
    """A decoded value outside its type's constraint; `path` is filled in on the way out."""

    def __init__(self, reason: str) -> None:
        super().__init__(reason)
        self.reason = reason
        self.path: list[str] = []

    def __str__(self) -> str:
        return f"{''.join(reversed(self.path)).lstrip('.')}: {self.reason}"


def _needs_check(minimum: int | None, maximum: int | None) -> bool:
    if minimum is None or maximum is None:
        return False
    count = maximum - minimum + 1
    return count & (count - 1) != 0


def build_checker(type_: Any) -> Checker | None:
    """The decode-time checker of a compiled type, None if nothing can be out of range."""
    return _build(type_)


def _build(type_: Any) -> Checker | None:
    if isinstance(type_, per.Sequence):
        return _sequence(type_)
    if isinstance(type_, uper.SequenceOf):
        return _sequence_of(type_)
    if isinstance(type_, per.Choice):
        return _choice(type_)
    if isinstance(type_, uper.Integer):
        return _integer(type_)
    if isinstance(type_, uper.KnownMultiplierStringType):
        return _sized(type_, len)
    return None  # BIT/OCTET STRING sizes, enumerations, booleans: exact by construction


def _integer(type_: Any) -> Checker | None:
    low, high = type_.minimum, type_.maximum
    if type_.has_extension_marker or not _needs_check(low, high):
        return None

    def check(value: int) -> None:
        if not low <= value <= high:
            raise ConstraintViolation(f"{value} outside {low}..{high}")

    return check


def _sized(type_: Any, size: Callable[[Any], int]) -> Checker | None:
    low, high = type_.minimum, type_.maximum
    if type_.has_extension_marker or not _needs_check(low, high):
        return None

    def check(value: Any) -> None:
        if not low <= size(value) <= high:
            raise ConstraintViolation(f"size {size(value)} outside {low}..{high}")

    return check


def _sequence_of(type_: Any) -> Checker | None:
    size_check = _sized(type_, len)
    element = _build(type_.element_type)
    if size_check is None and element is None:
        return None

    def check(value: list[Any]) -> None:
        if size_check is not None:
            size_check(value)
        if element is not None:
            for i, item in enumerate(value):
                try:
                    element(item)
                except ConstraintViolation as exc:
                    exc.path.append(f"[{i}]")
                    raise

    return check


def _sequence(type_: Any) -> Checker | None:
    members = [
        (m.name, c)
        for m in list(type_.root_members) + list(type_.additions or [])
        if (c := _build(m)) is not None
    ]
    if not members:
        return None

    def check(value: dict[str, Any]) -> None:
        for name, member_check in members:
            if name in value:
                try:
                    member_check(value[name])
                except ConstraintViolation as exc:
                    exc.path.append(f".{name}")
                    raise

    return check


def _choice(type_: Any) -> Checker | None:
    alternatives = {
        m.name: c
        for table in (type_.root_index_to_member, type_.additions_index_to_member or {})
        for m in table.values()
        if (c := _build(m)) is not None
    }
    if not alternatives:
        return None

    def check(value: tuple[str, Any]) -> None:
        name, inner = value
        alternative = alternatives.get(name)
        if alternative is not None:
            try:
                alternative(inner)
            except ConstraintViolation as exc:
                exc.path.append(f".{name}")
                raise

    return check
