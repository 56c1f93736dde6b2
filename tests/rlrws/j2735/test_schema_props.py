"""Schema-wide property tests: any value of the modelled subset (including members the typed
layer leaves out: road segments, maneuver assist, advisory speeds, computed lanes, regional
extensions) survives UPER and the canonical JSON form both ways.

The strategy is derived from the compiled asn1tools type tree, so it follows the schema.
"""

from __future__ import annotations

from hypothesis import given, settings
from hypothesis import strategies as st
from support.j2735_values import values_of

from rlrws.j2735.canonical import from_canonical, to_canonical
from rlrws.j2735.frame import RawMessage, decode_raw, encode_raw
from rlrws.j2735.schema import MESSAGE_TYPES, spec

messages = st.sampled_from(sorted(MESSAGE_TYPES.items())).flatmap(
    lambda item: values_of(spec().types[item[1]].type).map(
        lambda v: RawMessage(item[0], item[1], v)
    )
)


@settings(max_examples=50, deadline=None)
@given(messages)
def test_any_modelled_value_survives_uper_and_canonical_json(raw: RawMessage) -> None:
    data = encode_raw(raw.message_id, raw.value)
    decoded = decode_raw(data)
    assert decoded == raw
    assert from_canonical(to_canonical(decoded)) == raw
