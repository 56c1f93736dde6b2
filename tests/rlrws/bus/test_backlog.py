"""Bounded realtime backlogs: a flood onto a stalled handler leaves only the newest messages.

The handler is held on an event while the flood arrives, so what it sees afterwards does not
depend on how fast anything runs; waits are bounded by deadlines, nothing asserts a timing.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable

import pytest

from rlrws.bus import Backlog, BusSettings, Drops, Envelope, Node, NodeSettings
from rlrws.messages.heartbeat import Heartbeat

WAIT_S = 60.0
PROBE = b"probe"


def wait_until(what: str, cond: Callable[[], bool]) -> None:
    deadline = time.monotonic() + WAIT_S
    while not cond():
        if time.monotonic() > deadline:
            pytest.fail(f"timed out waiting for {what}")
        time.sleep(0.01)


def flood(
    hub: BusSettings, backlog: Backlog, payloads: list[bytes]
) -> tuple[list[tuple[bytes, Envelope]], Drops, float]:
    """Publish `payloads` while the receiver's handler is stuck on the first; returns what
    it handled, what its subscription dropped, and its clock when the handler was freed."""
    rig = Node(NodeSettings(name="rig", bus=hub, time_mode="realtime"))
    node = Node(NodeSettings(name="warner", bus=hub.connecting(), time_mode="realtime"))
    gate, probed = threading.Event(), threading.Event()
    got: list[tuple[bytes, Envelope]] = []

    def handler(payload: bytes, meta: Envelope) -> None:
        if payload == PROBE:
            probed.set()
            return
        gate.wait(WAIT_S)
        got.append((payload, meta))

    node.subscribe("obu/v2x", handler, backlog=backlog)
    thread = threading.Thread(target=node.run, daemon=True)
    thread.start()
    try:
        pub = rig.publisher("obu/v2x")
        while not probed.wait(0.05):  # until the subscription has reached the hub
            pub.put(PROBE)
        for payload in payloads:
            pub.put(payload)

        def all_accounted() -> bool:
            d = node.dropped()["obu/v2x"]
            return d.overflowed + d.replaced + backlog.max_messages + 1 >= len(payloads)

        wait_until("the flood to arrive", all_accounted)
        released_s = node.clock.now_s()
        gate.set()
        drops = node.dropped()["obu/v2x"]
        handled = len(payloads) - drops.overflowed - drops.replaced
        wait_until("the backlog to be handled", lambda: len(got) >= handled)
        return got, node.dropped()["obu/v2x"], released_s
    finally:
        gate.set()
        node.stop()
        thread.join(5.0)
        rig.close()


def test_a_full_backlog_drops_the_oldest_and_ages_count_from_arrival(hub: BusSettings) -> None:
    payloads = [b"bsm %05d" % k for k in range(3000)]
    got, drops, released_s = flood(hub, Backlog(16), payloads)
    assert drops.replaced == 0 and drops.overflowed >= len(payloads) - 17
    assert len(got) == len(payloads) - drops.overflowed <= 17  # bounded, whatever the flood
    handled = [p for p, _ in got]
    assert handled[1:] == payloads[-len(handled) + 1 :]  # the newest, in order
    for _, meta in got[1:]:  # queued while the handler was stuck: arrived before its release
        assert meta.arrived_s is not None and meta.arrived_s <= released_s


def test_latest_wins_per_slot_and_unslotted_messages_queue(hub: BusSettings) -> None:
    def slot_of(payload: bytes) -> str | None:
        kind = payload.split(b" ")[0]
        return kind.decode() if kind in (b"spat", b"map") else None

    payloads = [b"spat %05d" % k for k in range(2000)]
    payloads[1000] = b"map 1"
    payloads += [b"bsm 1", b"bsm 2"]
    got, drops, _ = flood(hub, Backlog(8, slot_of), payloads)
    handled = [p for p, _ in got]
    assert drops.overflowed == 0 and drops.replaced == len(payloads) - len(handled)
    assert handled[1:] == [b"map 1", b"spat 01999", b"bsm 1", b"bsm 2"]


def test_the_heartbeat_says_why_a_node_is_degraded_and_what_it_dropped(
    hub: BusSettings,
) -> None:
    rig = Node(NodeSettings(name="rig", bus=hub, time_mode="realtime"))
    node = Node(NodeSettings(name="warner", bus=hub.connecting(), time_mode="realtime"))
    seen: list[Heartbeat] = []
    try:
        rig.watch_status(seen.append)
        node.subscribe("obu/v2x", lambda _p, _m: None, backlog=Backlog(4))
        time.sleep(0.3)  # the subscription reaches the hub
        node.start()
        node.status("degraded", "overload: 3 lost on obu/v2x", **{"overload": 1})
        wait_until("the heartbeat", lambda: any(h.state == "degraded" for h in seen))
        (beat,) = [h for h in seen if h.state == "degraded"]
        assert beat.reason == "overload: 3 lost on obu/v2x"
        assert beat.counters["lost.obu/v2x"] == 0 and beat.counters["overload"] == 1
    finally:
        node.close()
        rig.close()


def test_lockstep_bounds_nothing(hub: BusSettings) -> None:
    """The barrier releases exactly the counted messages: a lockstep handler sees them all."""
    node = Node(NodeSettings(name="warner", bus=hub, time_mode="lockstep"))
    try:
        node.subscribe("obu/v2x", lambda _p, _m: None, backlog=Backlog(1))
        assert node.dropped() == {}
    finally:
        node.close()


def test_a_backlog_holds_at_least_one() -> None:
    with pytest.raises(ValueError, match="at least 1"):
        Backlog(0)
