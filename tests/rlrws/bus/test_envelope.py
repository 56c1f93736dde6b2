from __future__ import annotations

import contextlib
import dataclasses
import math
import struct

import pytest
from hypothesis import given
from hypothesis import strategies as st

from rlrws.bus.envelope import (
    Envelope,
    EnvelopeError,
    decode,
    decode_sample,
    encode,
    encode_batch,
)


def test_round_trip_keeps_exact_times() -> None:
    env = Envelope("rsu-sim", 42, 0.1 + 0.2, 0.1 + 0.2 + 0.15)
    back = decode(encode(env), "v2x/air")
    assert back == Envelope("rsu-sim", 42, env.created_s, env.deliver_at_s, "v2x/air")


@given(st.binary(max_size=80))
def test_garbage_only_ever_raises_envelope_error(data: bytes) -> None:
    with contextlib.suppress(EnvelopeError):
        decode(data)


@pytest.mark.parametrize(
    ("data", "message"),
    [
        (None, "no attachment"),
        (b"RW", "shorter"),
        (encode(Envelope("a", 1, 0.0, 0.0)).replace(b"RW", b"XX"), "magic"),
        (encode(Envelope("a", 1, 0.0, 0.0)) + b"x", "header says"),
        (encode(Envelope("a", 1, 1.0, 0.5)), "before created_s"),
        (encode(Envelope("a", 1, math.nan, 0.5)), "non-finite"),
    ],
)
def test_defects_are_named(data: bytes | None, message: str) -> None:
    with pytest.raises(EnvelopeError, match=message):
        decode(data)


_message = st.tuples(
    st.integers(0, 2**64 - 1),
    st.floats(-1e6, 1e6),
    st.floats(0, 10),
    st.binary(max_size=40),
)


@given(st.lists(_message, min_size=1, max_size=30))
def test_a_batch_unpacks_into_its_messages_in_order(messages: list) -> None:
    envelopes = [Envelope("obu-sim", seq, c, c + d) for seq, c, d, _ in messages]
    payloads = [p for *_, p in messages]
    attachment, payload = encode_batch(envelopes, payloads)
    got = decode_sample(attachment, payload, "can/vehicle", 7.5)
    assert got == [
        (Envelope("obu-sim", e.seq, e.created_s, e.deliver_at_s, "can/vehicle", 7.5), p)
        for e, p in zip(envelopes, payloads, strict=True)
    ]


def test_a_single_envelope_is_one_message() -> None:
    env = Envelope("rsu-sim", 3, 1.0, 1.15)
    assert decode_sample(encode(env), b"spat", "v2x/air", 2.0) == [
        (Envelope("rsu-sim", 3, 1.0, 1.15, "v2x/air", 2.0), b"spat")
    ]


def test_a_batch_is_one_publishers() -> None:
    with pytest.raises(ValueError, match="one publisher"):
        encode_batch([Envelope("a", 0, 0.0, 0.0), Envelope("b", 0, 0.0, 0.0)], [b"", b""])


_GOOD = encode_batch(
    [Envelope("obu-sim", 1, 0.0, 0.1), Envelope("obu-sim", 2, 0.02, 0.12)], [b"ab", b"cde"]
)


def _item_at(index: int) -> int:
    return 7 + len("obu-sim") + 28 * index  # the batch head, the name, earlier messages


def _with(attachment: bytes, at: int, value: bytes) -> bytes:
    return attachment[:at] + value + attachment[at + len(value) :]


@pytest.mark.parametrize(
    ("attachment", "payload", "message"),
    [
        (_GOOD[0][:5], _GOOD[1], "shorter"),
        (_with(_GOOD[0], 0, b"XX"), _GOOD[1], "magic"),
        (_with(_GOOD[0], 3, struct.pack("<H", 0)), b"", "no messages"),
        (_with(_GOOD[0], 3, struct.pack("<H", 3)), _GOOD[1], "header says"),
        (_GOOD[0] + b"x", _GOOD[1], "header says"),
        (_GOOD[0], _GOOD[1][:-1], "messages say 5"),
        (_GOOD[0], _GOOD[1] + b"x", "messages say 5"),
        (_with(_GOOD[0], 7, b"\xff"), _GOOD[1], "not UTF-8"),
        (_with(_GOOD[0], _item_at(1) + 8, struct.pack("<d", math.inf)), _GOOD[1], "message 1"),
        (_with(_GOOD[0], _item_at(0) + 16, struct.pack("<d", -1.0)), _GOOD[1], "before"),
    ],
)
def test_a_malformed_batch_is_refused_whole_by_name(
    attachment: bytes, payload: bytes, message: str
) -> None:
    with pytest.raises(EnvelopeError, match=message):
        decode_sample(attachment, payload)


@given(st.binary(max_size=120), st.binary(max_size=40))
def test_garbage_batches_only_ever_raise_envelope_error(tail: bytes, payload: bytes) -> None:
    with contextlib.suppress(EnvelopeError):
        decode_sample(b"RW\x02" + tail, payload)


@given(
    st.text(min_size=1, max_size=8),
    st.integers(0, 2**32),
    st.floats(0, 1e6),
    st.floats(0, 1e6),
    st.floats(0, 1e6),
)
def test_arrived_at_stamps_the_arrival_and_keeps_the_rest(
    publisher: str, seq: int, created_s: float, deliver_at_s: float, arrived_s: float
) -> None:
    sent = Envelope(publisher, seq, created_s, deliver_at_s, "v2x/air")
    assert sent.arrived_at(arrived_s) == dataclasses.replace(sent, arrived_s=arrived_s)
