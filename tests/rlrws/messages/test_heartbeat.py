"""Heartbeats: a node's own parses back; a foreign one needs only a name and a state."""

from __future__ import annotations

import pytest

from rlrws.messages.base import MessageError
from rlrws.messages.heartbeat import Heartbeat


def test_round_trip() -> None:
    sent = Heartbeat(
        name="rsu-sim",
        state="degraded",
        reason="overload: 12 lost on obu/v2x",
        ready=False,
        t_s=1.5,
        wall_unix_s=1.8e9,
        counters={"truth.rejected": 2},
        waiting_for=["rig/truth/signal 0/1"],
    )
    assert Heartbeat.from_json(sent.to_json_bytes()) == Heartbeat.from_dict(sent.to_dict())


def test_a_node_that_does_not_say_is_ready() -> None:
    heartbeat = Heartbeat.from_json(b'{"name": "other", "state": "ok", "x": 1}')
    assert heartbeat.ready and heartbeat.counters == {} and heartbeat.t_s is None


@pytest.mark.parametrize(
    ("payload", "field"),
    [(b'{"name": "bogus"}', "state"), (b'{"name": "a", "state": "asleep"}', "state")],
)
def test_a_malformed_heartbeat_names_the_field(payload: bytes, field: str) -> None:
    with pytest.raises(MessageError, match=field):
        Heartbeat.from_json(payload)
