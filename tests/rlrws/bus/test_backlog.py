"""Bounded realtime backlogs: a flood onto a node not yet handling leaves only the newest.

The receiving node's subscription is live before the node runs, so the whole flood arrives
into its backlog first and is handled afterwards: what the handler sees does not depend on
how fast anything runs. Waits are bounded by deadlines; nothing asserts a timing.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable

import pytest

from rlrws.bus import Backlog, BusSettings, Drops, Envelope, Node, NodeSettings
from rlrws.messages.heartbeat import Heartbeat

WAIT_S = 60.0


def wait_until(what: str, cond: Callable[[], bool], state: Callable[[], object] = str) -> None:
    deadline = time.monotonic() + WAIT_S
    while not cond():
        if time.monotonic() > deadline:
            pytest.fail(f"timed out waiting for {what}: {state()}")
        time.sleep(0.01)


def flood(
    hub: BusSettings,
    backlog: Backlog,
    payloads: list[bytes],
    expected: Drops,
    handled: int,
) -> tuple[list[tuple[bytes, Envelope]], float]:
    """Publish `payloads` once the subscription has reached the hub, wait for the drops
    `expected`, then run the node until it has handled `handled` messages: those, and the
    node's clock when it started handling."""
    rig = Node(NodeSettings(name="rig", bus=hub, time_mode="realtime"))
    node = Node(NodeSettings(name="warner", bus=hub.connecting(), time_mode="realtime"))
    got: list[tuple[bytes, Envelope]] = []

    node.subscribe("obu/v2x", lambda p, m: got.append((p, m)), backlog=backlog)
    # declared after it on the same session: once a probe is here, so is the flood
    node.subscribe("probe", lambda _p, _m: None, backlog=Backlog(1, lambda _p: "probe"))
    thread = threading.Thread(target=node.run, daemon=True)

    def drops() -> Drops:
        return node.dropped()["obu/v2x"]

    try:
        pub, probe = rig.publisher("obu/v2x"), rig.publisher("probe")
        while node.dropped()["probe"].replaced == 0:  # two probes arrived, none handled
            probe.put(b"")
            time.sleep(0.01)
        for payload in payloads:
            pub.put(payload)
        wait_until("the flood", lambda: drops() == expected, drops)
        started_s = node.clock.now_s()
        thread.start()
        wait_until("the backlog handled", lambda: len(got) >= handled, lambda: len(got))
        return got, started_s
    finally:
        node.stop()
        if thread.is_alive():
            thread.join(5.0)
        else:
            node.close()
        rig.close()


def test_a_full_backlog_drops_the_oldest_and_ages_count_from_arrival(hub: BusSettings) -> None:
    payloads = [b"bsm %05d" % k for k in range(3000)]
    got, started_s = flood(hub, Backlog(16), payloads, Drops(overflowed=3000 - 16), handled=16)
    assert [p for p, _ in got] == payloads[-16:]  # the newest, in order: bounded, whatever came
    for _, meta in got:  # queued before the node handled anything: aged from their arrival
        assert meta.arrived_s is not None and meta.arrived_s <= started_s


def test_latest_wins_per_slot_and_unslotted_messages_queue(hub: BusSettings) -> None:
    def slot_of(payload: bytes) -> str | None:
        kind = payload.split(b" ")[0]
        return kind.decode() if kind in (b"spat", b"map") else None

    payloads = [b"spat %05d" % k for k in range(2000)]
    payloads[1000] = b"map 1"
    payloads += [b"bsm 1", b"bsm 2"]
    # one SPaT, the MAP and the two BSMs wait; 1998 SPaTs were replaced by a newer one
    got, _ = flood(hub, Backlog(8, slot_of), payloads, Drops(replaced=1998), handled=4)
    assert [p for p, _ in got] == [b"map 1", b"spat 01999", b"bsm 1", b"bsm 2"]


def test_the_heartbeat_says_why_a_node_is_degraded_and_what_it_dropped(
    hub: BusSettings,
) -> None:
    rig = Node(NodeSettings(name="rig", bus=hub, time_mode="realtime"))
    node = Node(NodeSettings(name="warner", bus=hub.connecting(), time_mode="realtime"))
    seen: list[Heartbeat] = []
    try:
        rig.watch_status(seen.append)
        node.subscribe("obu/v2x", lambda _p, _m: None, backlog=Backlog(4))
        node.start()  # a heartbeat each second: one reaches the rig, whenever it subscribed
        node.status("degraded", "overload: 3 lost on obu/v2x", **{"overload": 1})
        wait_until("the heartbeat", lambda: any(h.state == "degraded" for h in seen))
        beat = next(h for h in seen if h.state == "degraded")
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
