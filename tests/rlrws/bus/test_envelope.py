from __future__ import annotations

import contextlib
import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from rlrws.bus.envelope import Envelope, EnvelopeError, decode, encode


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
