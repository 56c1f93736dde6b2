"""The raw channel's message layout (`rlrws.bus.mcap_format.raw_message`)."""

from __future__ import annotations

import base64
import json

from hypothesis import given
from hypothesis import strategies as st

from rlrws.bus import mcap_format

_time = st.one_of(st.floats(), st.integers(-(2**60), 2**60))


@given(st.binary(max_size=64), _time, _time)
def test_a_raw_message_is_the_json_of_its_payload_and_times(
    payload: bytes, created_s: float, deliver_at_s: float
) -> None:
    body = {"created_s": created_s, "deliver_at_s": deliver_at_s}
    as_json = json.dumps(body, separators=(",", ":"))[1:]
    expected = b'{"data":"' + base64.b64encode(payload) + b'",' + as_json.encode()
    assert mcap_format.raw_message(payload, created_s, deliver_at_s) == expected
