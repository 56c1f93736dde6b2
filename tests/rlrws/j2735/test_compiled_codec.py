"""The compiled UPER codec (rlrws.j2735.fast) is bit-exact with asn1tools: same bytes from the
same value, the same value (member order, Python types) from the same bytes, and where it
gives up, `decode_type`/`encode_type` give asn1tools' value or error, so verdicts stay the
reference's."""

from __future__ import annotations

import logging
import sys
from datetime import UTC, datetime
from typing import Any

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from support.j2735_testdata import frame_table, needs_interop, sample_bytes
from support.j2735_values import values_of

from rlrws.dot2.secured import is_secured, unwrap
from rlrws.j2735 import fast
from rlrws.j2735.errors import DecodeError, EncodeError
from rlrws.j2735.examples import four_leg_map, rig_bsm, rig_spat
from rlrws.j2735.schema import (
    MESSAGE_TYPES,
    SCHEMA_PATH,
    compiled_codec,
    decode_type,
    encode_type,
    reference_decode_type,
    reference_encode_type,
    spec,
)
from rlrws.j2735.typed_codec import message_to_raw

needs_compiled = pytest.mark.skipif(
    compiled_codec("SPAT") is None,
    reason="the compiled J2735 codec is not built here (make compiled)",
)
pytestmark = needs_compiled

IDS = {name: message_id for message_id, name in MESSAGE_TYPES.items()}

messages = st.sampled_from(sorted(IDS)).flatmap(
    lambda name: values_of(spec().types[name].type).map(lambda v: (name, v))
)


def same(a: Any, b: Any) -> bool:
    """Equal, and equal in form: member order, bool vs int, bytes vs bytearray."""
    return bool(a == b) and repr(a) == repr(b)


def outcome(call: Any, *args: Any) -> tuple[str, str]:
    """What a codec call gives, as a comparable pair: the value's repr or the error."""
    try:
        return ("value", repr(call(*args)))
    except (DecodeError, EncodeError) as exc:
        return (type(exc).__name__, f"{exc} @ {getattr(exc, 'field', '')}")


def compiled(type_name: str) -> tuple[Any, Any]:
    pair = compiled_codec(type_name)
    assert pair is not None
    return pair


def frame_of(name: str, inner: bytes) -> dict[str, Any]:
    return {"messageId": IDS[name], "value": inner}


@settings(max_examples=100, deadline=None)
@given(messages)
def test_any_value_of_the_schema_encodes_and_decodes_as_asn1tools_does(
    message: tuple[str, Any],
) -> None:
    name, value = message
    reference = bytes(spec().encode(name, value, check_constraints=True))
    decode, encode = compiled(name)
    assert encode(value) == reference  # never gives up on a value of the schema's root
    assert same(decode(reference), spec().decode(name, reference))
    assert outcome(decode_type, name, reference) == outcome(reference_decode_type, name, reference)

    frame_value = frame_of(name, reference)
    frame = bytes(spec().encode("MessageFrame", frame_value, check_constraints=True))
    decode_frame, encode_frame = compiled("MessageFrame")
    assert encode_frame(frame_value) == frame
    assert same(decode_frame(frame), spec().decode("MessageFrame", frame))


def mutated(data: bytes, flips: list[tuple[int, int]], cut: int | None) -> bytes:
    out = bytearray(data)
    for position, mask in flips:
        if out:
            out[position % len(out)] ^= mask
    return bytes(out if cut is None else out[: cut % (len(out) + 1)])


flips = st.lists(st.tuples(st.integers(0, 4096), st.integers(1, 255)), max_size=3)


@settings(max_examples=120, deadline=None)
@given(messages, flips, st.none() | st.integers(0, 4096))
def test_mutated_bytes_decode_as_asn1tools_or_fall_back(
    message: tuple[str, Any], flips: list[tuple[int, int]], cut: int | None
) -> None:
    name, value = message
    data = mutated(bytes(spec().encode(name, value)), flips, cut)
    for type_name, payload in ((name, data), ("MessageFrame", data)):
        assert_decodes_as_reference(type_name, payload)


@settings(max_examples=200, deadline=None)
@given(st.sampled_from([*sorted(IDS), "MessageFrame"]), st.binary(max_size=96))
def test_random_bytes_decode_as_asn1tools_or_fall_back(type_name: str, data: bytes) -> None:
    assert_decodes_as_reference(type_name, data)


def assert_decodes_as_reference(type_name: str, data: bytes) -> bool:
    """The compiled decoder gives asn1tools' checked value or gives up; decode_type gives
    exactly what the reference gives. True if the compiled decoder gave the value."""
    decode, _ = compiled(type_name)
    reference = outcome(reference_decode_type, type_name, data)
    try:
        value = decode(data)
    except Exception:  # noqa: BLE001 - giving up is allowed, whatever the reason
        given_value = False
    else:
        assert reference == ("value", repr(value))
        given_value = True
    assert outcome(decode_type, type_name, data) == reference
    return given_value


@needs_interop
def test_every_interop_vector_decodes_and_re_encodes_as_asn1tools_does() -> None:
    names = sorted(frame_table())
    assert names
    by_compiled = 0
    for sample in names:
        data = sample_bytes(sample)
        if is_secured(data):
            data = unwrap(data)
        by_compiled += assert_decodes_as_reference("MessageFrame", data)
        frame = reference_decode_type("MessageFrame", data)
        type_name = MESSAGE_TYPES.get(frame["messageId"])
        if type_name is None:
            continue
        inner = frame["value"]
        by_compiled += assert_decodes_as_reference(type_name, inner)
        value = reference_decode_type(type_name, inner)
        assert outcome(encode_type, type_name, value) == outcome(
            reference_encode_type, type_name, value
        )
        assert outcome(encode_type, "MessageFrame", frame) == outcome(
            reference_encode_type, "MessageFrame", frame
        )
    assert by_compiled >= len(names)  # the frames at least: the fast path is really taken


def rig_values() -> dict[str, Any]:
    spat = rig_spat(datetime(2026, 12, 14, 21, 30, 5, 250_000, tzinfo=UTC))
    return {MESSAGE_TYPES[i]: v for i, v in map(message_to_raw, (spat, four_leg_map(), rig_bsm()))}


def test_the_rig_messages_take_the_compiled_path() -> None:
    for name, value in rig_values().items():
        decode, encode = compiled(name)
        data = encode(value)
        assert data == reference_encode_type(name, value)
        assert same(decode(data), reference_decode_type(name, data))


def edited(value: Any, path: tuple[Any, ...], new: Any) -> Any:
    """A deep copy of `value` with the member at `path` replaced (or removed: `new` is
    REMOVE)."""
    if not path:
        return new
    if isinstance(value, dict):
        out = dict(value)
        if new is REMOVE and len(path) == 1:
            del out[path[0]]
        else:
            out[path[0]] = edited(value.get(path[0]), path[1:], new)
        return out
    if isinstance(value, list):
        return [edited(v, path[1:], new) if i == path[0] else v for i, v in enumerate(value)]
    raise AssertionError(f"cannot edit {value!r} at {path}")


REMOVE = object()

#: Values the compiled encoder must give back: outside a root range, of another Python type,
#: an unknown or missing member, an extension alternative.
OUT_OF_ROOT = [
    ("SPAT", ("intersections", 0, "revision"), 128),
    ("SPAT", ("intersections", 0, "revision"), -1),
    ("SPAT", ("intersections", 0, "revision"), True),
    ("SPAT", ("intersections", 0, "revision"), 2**70),
    ("SPAT", ("intersections", 0, "revision"), 1.0),
    ("SPAT", ("intersections", 0, "name"), "Kreuzung \u00fc"),
    ("SPAT", ("intersections", 0, "name"), ""),
    ("SPAT", ("intersections", 0, "states"), []),
    ("SPAT", ("intersections", 0, "states"), ()),
    ("SPAT", ("intersections", 0, "status"), (b"\x00\x00", 15)),
    ("SPAT", ("intersections", 0, "status"), (b"\x00\x00\x80", 16)),
    ("SPAT", ("intersections", 0, "status"), (bytearray(b"\x00\x00"), 16)),
    ("SPAT", ("intersections", 0, "status"), (b"\x00", 16)),
    ("SPAT", ("intersections", 0, "revision"), REMOVE),
    ("SPAT", ("intersections", 0, "noSuchMember"), 1),
    ("SPAT", ("intersections", 0, "states", 0, "state-time-speed", 0, "eventState"), "green"),
    ("MapData", ("intersections", 0, "id", "id"), 65536),
    ("MapData", ("intersections", 0, "refPoint", "lat"), 900000002),
    ("BasicSafetyMessage", ("coreData", "id"), b"\x01\x02\x03"),
    ("BasicSafetyMessage", ("coreData", "id"), "abcd"),
    ("BasicSafetyMessage", ("coreData", "accuracy"), None),
]


@pytest.mark.parametrize(("name", "path", "new"), OUT_OF_ROOT)
def test_values_outside_the_root_go_to_asn1tools(
    name: str, path: tuple[Any, ...], new: Any
) -> None:
    value = edited(rig_values()[name], path, new)
    _, encode = compiled(name)
    with pytest.raises(Exception):  # noqa: B017, PT011 - any way of giving up will do
        encode(value)
    assert outcome(encode_type, name, value) == outcome(reference_encode_type, name, value)


def test_a_choice_given_as_a_list_goes_to_asn1tools() -> None:
    value = rig_values()["MapData"]
    node_list = value["intersections"][0]["laneSet"][0]["nodeList"]
    listed = edited(value, ("intersections", 0, "laneSet", 0, "nodeList"), list(node_list))
    _, encode = compiled("MapData")
    with pytest.raises(Exception):  # noqa: B017, PT011 - any way of giving up will do
        encode(listed)
    assert outcome(encode_type, "MapData", listed) == outcome(
        reference_encode_type, "MapData", listed
    )


@pytest.fixture
def fresh_codec() -> Any:
    """fast.codec() decided anew, and back to the real decision afterwards."""
    fast.codec.cache_clear()
    yield fast.codec
    fast.codec.cache_clear()


def test_the_environment_forces_the_reference_codec(
    fresh_codec: Any, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv(fast.CODEC_ENV, "reference")
    assert fresh_codec(SCHEMA_PATH) is None
    monkeypatch.delenv(fast.CODEC_ENV)
    fresh_codec.cache_clear()
    assert fresh_codec(SCHEMA_PATH) is not None


def test_a_module_built_for_another_schema_is_not_used(
    fresh_codec: Any, monkeypatch: pytest.MonkeyPatch, caplog: pytest.LogCaptureFixture
) -> None:
    monkeypatch.setattr(fast, "fingerprint", lambda *_: "another schema")
    with caplog.at_level(logging.WARNING, logger=fast.__name__):
        assert fresh_codec(SCHEMA_PATH) is None
        assert fresh_codec(SCHEMA_PATH) is None  # decided once: said once
    assert [r.getMessage() for r in caplog.records] == [
        "the compiled J2735 codec is out of date (make compiled): using asn1tools"
    ]


def test_a_missing_module_means_the_reference_codec(
    fresh_codec: Any, monkeypatch: pytest.MonkeyPatch, caplog: pytest.LogCaptureFixture
) -> None:
    monkeypatch.setitem(sys.modules, "rlrws.j2735.fast._uper", None)  # import fails
    with caplog.at_level(logging.WARNING, logger=fast.__name__):
        assert fresh_codec(SCHEMA_PATH) is None
    assert "not built" in caplog.text
