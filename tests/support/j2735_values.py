"""Hypothesis strategies for asn1tools values of the J2735 schema, derived from the compiled
asn1tools type tree (so they follow the schema): every root member, OPTIONALs present or
not, every CHOICE alternative of the root, sizes from the minimum up to a small cap.
"""

from __future__ import annotations

from typing import Any

from asn1tools.codecs import per, uper
from hypothesis import strategies as st

from rlrws.j2735.schema import encode_type, spec

MAX_LIST = 2  # keeps examples small; sizes above the minimum are still exercised
PART_II = ["partII-Id", "partII-Value"]


def part_ii_contents() -> st.SearchStrategy[dict[str, Any]]:
    """Part II 0 carries a real VehicleSafetyExtensions (canonical JSON decodes it); other
    ids carry any octets (they stay undecoded)."""
    safety = values_of(spec().types["VehicleSafetyExtensions"].type).map(
        lambda v: {"partII-Id": 0, "partII-Value": encode_type("VehicleSafetyExtensions", v)}
    )
    other = st.fixed_dictionaries(
        {"partII-Id": st.integers(1, 63), "partII-Value": st.binary(min_size=1, max_size=12)}
    )
    return safety | other


def values_of(type_: Any) -> st.SearchStrategy[Any]:
    if isinstance(type_, per.Sequence) and [m.name for m in type_.root_members] == PART_II:
        return part_ii_contents()
    if isinstance(type_, per.Sequence):
        members = {
            m.name: st.tuples(st.booleans() if m.optional else st.just(True), values_of(m))
            for m in type_.root_members
        }
        return st.fixed_dictionaries(members).map(
            lambda d: {name: v for name, (present, v) in d.items() if present}
        )
    if isinstance(type_, uper.SequenceOf):
        low = type_.minimum or 0
        high = max(low, min(type_.maximum if type_.maximum is not None else MAX_LIST, MAX_LIST))
        return st.lists(values_of(type_.element_type), min_size=low, max_size=high)
    if isinstance(type_, per.Choice):
        return st.one_of(
            [
                values_of(m).map(lambda v, n=m.name: (n, v))
                for m in type_.root_index_to_member.values()
            ]
        )
    if isinstance(type_, uper.BitString):
        n = type_.minimum
        return st.integers(0, (1 << n) - 1).map(
            lambda v: (
                ((v << (-n % 8)) & ((1 << (8 * ((n + 7) // 8))) - 1)).to_bytes((n + 7) // 8, "big"),
                n,
            )
        )
    if isinstance(type_, uper.OctetString):
        low = type_.minimum or 0
        high = type_.maximum if type_.maximum is not None else 12
        return st.binary(min_size=low, max_size=high)
    if isinstance(type_, per.Enumerated):
        return st.sampled_from(sorted(type_.root_index_to_data.values()))
    if isinstance(type_, per.Boolean):
        return st.booleans()
    if isinstance(type_, uper.Integer):
        return st.integers(type_.minimum, type_.maximum)
    if isinstance(type_, uper.KnownMultiplierStringType):
        ascii_ = st.characters(min_codepoint=0, max_codepoint=127)
        return st.text(alphabet=ascii_, min_size=type_.minimum, max_size=min(type_.maximum, 8))
    raise AssertionError(f"no strategy for {type_!r}")
