from __future__ import annotations

import math

import pytest

from rlrws.bus.clock import Timer
from rlrws.bus.envelope import Envelope
from rlrws.bus.lockstep import Ack, EventQueue, Grant


def _env(pub: str, key: str, seq: int, at: float) -> Envelope:
    return Envelope(pub, seq, at - 0.15, at, key)


def test_only_counted_messages_are_released_and_run_in_time_order() -> None:
    queue = EventQueue()
    fired: list[float] = []
    queue.add_timer(Timer(0.2, fired.append))
    queue.add(0, _env("b", "k", 0, 0.2), b"b0")
    queue.add(0, _env("a", "k", 0, 0.2), b"a0")
    queue.add(0, _env("a", "k", 1, 0.1), b"a1")
    queue.add(0, _env("a", "k", 2, 0.05), b"a2")  # arrived, but not counted yet
    wants = [lambda key: key == "k"]
    assert queue.release({"a": {"k": 2}, "b": {"k": 1}}, wants) == []
    order = [e.payload if not isinstance(e, Timer) else "timer" for e in _drain(queue, 0.2)]
    assert order == ["timer", b"a1", b"a0", b"b0", "timer"]
    assert queue.next_event_s() == 0.05  # the uncounted message is still pending
    assert fired == [0.0, 0.2]


def _drain(queue: EventQueue, t_s: float) -> list[object]:
    events = []
    for event in queue.pop_due(t_s):
        events.append(event)
        if isinstance(event, Timer):
            event.handler(event.due_s)
            event.fired()
    return events


def test_missing_messages_are_reported_until_they_arrive() -> None:
    queue = EventQueue()
    wants = [lambda key: True]
    missing = queue.release({"a": {"k": 2}}, wants)
    assert [(m.publisher, m.key, m.have, m.need) for m in missing] == [("a", "k", 0, 2)]
    queue.add(0, _env("a", "k", 0, 1.0), b"x")
    queue.add(0, _env("a", "k", 1, 1.0), b"y")
    assert queue.release({"a": {"k": 2}}, wants) == []


def test_unsubscribed_keys_are_not_awaited_and_foreign_publishers_dropped() -> None:
    queue = EventQueue()
    queue.add(0, _env("stranger", "k", 0, 1.0), b"x")
    assert queue.release({"a": {"other": 3}}, [lambda key: key == "k"]) == []
    assert queue.foreign_dropped == 1
    assert math.isinf(queue.next_event_s())


def test_each_subscription_stream_gets_its_own_copy() -> None:
    queue = EventQueue()
    queue.add(0, _env("a", "k", 0, 1.0), b"x")
    queue.add(1, _env("a", "k", 0, 1.0), b"x")
    assert queue.release({"a": {"k": 1}}, [lambda key: True, lambda key: True]) == []
    assert [e.stream for e in queue.pop_due(1.0)] == [0, 1]


def test_grant_and_ack_round_trip_and_reject_garbage() -> None:
    grant = Grant(3, 0.30000000000000004, {"rig": {"truth/signal": 4}, "rsu": {}})
    assert Grant.from_json(grant.to_json()) == grant
    ack = Ack("rsu", 3, {"v2x/air": 2}, math.inf, 0.45)
    assert Ack.from_json(ack.to_json()) == ack
    full = Ack("rsu", 4, {"v2x/air": 3}, 0.5, 0.6, ("truth/*",), {"v2x/air": 0.15}, 0.5, True)
    assert Ack.from_json(full.to_json()) == full
    with pytest.raises(ValueError, match="publishes"):
        Ack.from_json(
            b'{"name": "a", "seq": 1, "sent": {}, "next_event_s": null,'
            b' "sent_min_deliver_at_s": null, "publishes": {"k": -1}}'
        )
    for garbage in (b"", b"{}", b'{"seq": "x", "t_s": 1, "counts": {}}', b"[1]"):
        with pytest.raises(ValueError, match="malformed grant"):
            Grant.from_json(garbage)
    with pytest.raises(ValueError, match="malformed ack"):
        Ack.from_json(
            b'{"name": "a", "seq": 1, "sent": {}, "next_event_s": NaN,'
            b' "sent_min_deliver_at_s": null}'
        )
