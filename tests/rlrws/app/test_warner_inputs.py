"""The warner under floods: bounded backlogs, the newest inputs, honest ages, overload said.

The issue's floods, scaled down: 20k SPaTs (and 2k fixes) onto a stalled warner node, and
10k connected BSMs with new ids. The warner's handlers are held on an event while the
SPaT flood arrives, so what they see does not depend on how fast anything runs; waits are
bounded by deadlines and nothing asserts a timing.
"""

from __future__ import annotations

import os
import threading
import time
from collections.abc import Callable, Iterator

import pytest
from support.warner_inputs import (
    RecordingCore,
    bsm_frame,
    feed_all,
    map_frame,
    shell,
    spat_frame,
)

from rlrws.app.freshness import Input
from rlrws.app.inputs import BacklogLosses, InputSettings, v2x_slot
from rlrws.bus import BusSettings, Drops, Envelope, Node, NodeSettings, keys
from rlrws.bus.config import free_port
from rlrws.common.display import NO_COLOR
from rlrws.common.types import WarningStatus

WAIT_S = 60.0
PROBE = b"probe"


def wait_until(what: str, cond: Callable[[], bool]) -> None:
    deadline = time.monotonic() + WAIT_S
    while not cond():
        if time.monotonic() > deadline:
            pytest.fail(f"timed out waiting for {what}")
        time.sleep(0.01)


@pytest.fixture
def hub() -> BusSettings:
    return BusSettings.hub(f"inputs-{os.getpid()}", free_port())


@pytest.fixture
def rig(hub: BusSettings) -> Iterator[Node]:
    node = Node(NodeSettings(name="rig", bus=hub, time_mode="realtime"))
    yield node
    node.close()


def test_a_spat_flood_leaves_the_newest_spat_its_true_age_and_an_overload(
    hub: BusSettings, rig: Node
) -> None:
    inputs = InputSettings()
    warner = Node(NodeSettings(name="warner", bus=hub.connecting(), time_mode="realtime"))
    s = shell()
    gate = threading.Event()
    probed = {keys.OBU_V2X: threading.Event(), keys.OBU_GNSS: threading.Event()}
    handled: dict[str, list[Envelope]] = {"v2x": [], "gnss": []}

    def on_v2x(payload: bytes, meta: Envelope) -> None:
        if payload == PROBE:
            probed[keys.OBU_V2X].set()
            return
        gate.wait(WAIT_S)  # a warner stuck (or slow) while the flood arrives
        assert meta.arrived_s is not None
        s.on_v2x(payload, meta.arrived_s)
        handled["v2x"].append(meta)

    def on_gnss(payload: bytes, meta: Envelope) -> None:
        if payload == PROBE:
            probed[keys.OBU_GNSS].set()
            return
        gate.wait(WAIT_S)
        assert meta.arrived_s is not None
        s.on_gnss(payload, meta.arrived_s)
        handled["gnss"].append(meta)

    warner.subscribe(keys.OBU_V2X, on_v2x, sends=False, backlog=inputs.v2x())
    warner.subscribe(keys.OBU_GNSS, on_gnss, sends=False, backlog=inputs.gnss())
    thread = threading.Thread(target=warner.run, daemon=True)
    thread.start()
    n_spat, n_gnss = 20_000, 2_000
    try:
        v2x, gnss = rig.publisher(keys.OBU_V2X), rig.publisher(keys.OBU_GNSS)
        for pub, key in ((v2x, keys.OBU_V2X), (gnss, keys.OBU_GNSS)):
            while not probed[key].wait(0.05):  # until the subscription has reached the hub
                pub.put(PROBE)
        base = warner.dropped()  # a probe may have replaced another
        v2x.put(map_frame())
        spat, fix = spat_frame(0.0, red_end_s=8.0), bsm_frame(110.0, 12.0)
        for k in range(n_spat):
            last_spat_seq = v2x.put(spat)
            if k % 10 == 0:
                last_fix_seq = gnss.put(fix)

        def replaced(key: str) -> int:
            return warner.dropped()[key].replaced - base[key].replaced

        def arrived() -> bool:
            return replaced(keys.OBU_V2X) >= n_spat - 2 and replaced(keys.OBU_GNSS) >= n_gnss - 2

        wait_until("the flood to arrive", arrived)
        gate.set()
        wait_until("the last SPaT", lambda: any(m.seq == last_spat_seq for m in handled["v2x"]))
        wait_until("the last fix", lambda: any(m.seq == last_fix_seq for m in handled["gnss"]))
        v2x_replaced = replaced(keys.OBU_V2X)
        drops = warner.dropped()
        now_s = warner.clock.now_s()
    finally:
        gate.set()
        warner.stop()
        thread.join(5.0)
    # bounded: what waited was one of each kind, whatever the flood
    assert len(handled["v2x"]) <= 3 and len(handled["gnss"]) <= 2
    assert drops[keys.OBU_V2X].overflowed == 0
    assert len(handled["v2x"]) + v2x_replaced == n_spat + 1
    # the newest SPaT and fix are what the warner holds, with their ages since arrival
    last_spat, last_fix = handled["v2x"][-1], handled["gnss"][-1]
    assert last_spat.seq == last_spat_seq and last_fix.seq == last_fix_seq
    assert last_spat.arrived_s is not None and last_fix.arrived_s is not None
    assert s.freshness.age_s(Input.SPAT, now_s) == pytest.approx(now_s - last_spat.arrived_s)
    assert s.freshness.age_s(Input.GNSS, now_s) == pytest.approx(now_s - last_fix.arrived_s)
    # and the warning says it was overloaded (at its own clock: inputs as fresh as they are)
    lost = BacklogLosses(inputs.max_replaced_per_cycle).lost(drops)
    assert lost is not None and "replaced by newer on obu/v2x" in lost
    t_s = max(last_spat.arrived_s, last_fix.arrived_s)
    s.predict(t_s)
    cycle = s.warn(t_s, lost)
    assert cycle.output.status is WarningStatus.DEGRADED and cycle.output.color == NO_COLOR
    assert cycle.reason.startswith("overload: ") and s.counters["overload"] == 1


def test_the_v2x_slot_is_the_message_type_and_intersection() -> None:
    spats = [spat_frame(0.1 * k, 8.0, intersection=i) for k in range(3) for i in (1821, 1822)]
    maps = [map_frame(i) for i in (1821, 1822)]
    slots = [v2x_slot(f) for f in spats + maps]
    assert slots[0] == slots[2] == slots[4] and slots[1] == slots[3] == slots[5]
    assert len(set(slots)) == 4  # SPaT and MAP of each intersection
    assert v2x_slot(bsm_frame(60.0, 9.0, temp_id=b"CV01")) is None  # BSMs queue
    assert v2x_slot(spats[0][:5]) == v2x_slot(spats[1][:5])  # cut short: per type alone


def test_two_rsus_spats_waiting_at_once_are_both_handled(hub: BusSettings, rig: Node) -> None:
    """A stalled warner gets, once it goes on, the newest SPaT and MAP of each intersection:
    the latest wins within an intersection, never across two."""
    warner = Node(NodeSettings(name="warner", bus=hub.connecting(), time_mode="realtime"))
    gate, probed = threading.Event(), threading.Event()
    handled: list[bytes] = []

    def on_v2x(payload: bytes, _meta: Envelope) -> None:
        if payload == PROBE:
            probed.set()
            return
        gate.wait(WAIT_S)
        handled.append(payload)

    warner.subscribe(keys.OBU_V2X, on_v2x, sends=False, backlog=InputSettings().v2x())
    thread = threading.Thread(target=warner.run, daemon=True)
    thread.start()
    n = 200
    try:
        v2x = rig.publisher(keys.OBU_V2X)
        while not probed.wait(0.05):
            v2x.put(PROBE)
        base = warner.dropped()[keys.OBU_V2X].replaced
        sent: list[bytes] = []
        for k in range(n):
            for i in (1821, 1822):
                sent.append(spat_frame(0.1 * k, 8.0 + k, intersection=i))
                v2x.put(sent[-1])
        for i in (1821, 1822):
            v2x.put(map_frame(i))

        def replaced() -> int:
            return warner.dropped()[keys.OBU_V2X].replaced - base

        wait_until("the SPaTs to arrive", lambda: replaced() >= 2 * n - 4)
        gate.set()
        wait_until("both MAPs", lambda: handled[-2:] == [map_frame(1821), map_frame(1822)])
    finally:
        gate.set()
        warner.stop()
        thread.join(5.0)
    spats = [f for f in handled if f in sent]
    assert sent[-2] in spats and sent[-1] in spats  # the newest SPaT of each intersection
    assert len(spats) + replaced() == 2 * n
    assert warner.dropped()[keys.OBU_V2X].overflowed == 0


def test_an_alarm_says_an_overload_and_leaves_it_to_the_warning_too() -> None:
    """Between two warnings the alarm peeks at the losses (`BacklogLosses.peek`); the
    warning cycle still takes them (`lost`), and only once."""
    s = shell()
    feed_all(s, now_s=0.0)
    s.predict(0.0)
    assert s.warn(0.0).output.status is WarningStatus.OK
    losses = BacklogLosses(InputSettings().max_replaced_per_cycle)
    drops = {"obu/v2x": Drops(overflowed=3)}
    peeked = losses.peek(drops)
    assert peeked == "3 lost on obu/v2x" and losses.peek(drops) == peeked
    alarm = s.alarm(0.2, peeked)
    assert alarm is not None and alarm.output.status is WarningStatus.DEGRADED
    assert alarm.reason == "overload: 3 lost on obu/v2x" and alarm.output.color == NO_COLOR
    feed_all(s, now_s=1.0)
    s.predict(1.0)
    assert s.warn(1.0, losses.lost(drops)).reason == "overload: 3 lost on obu/v2x"
    assert losses.lost(drops) is None and losses.peek(drops) is None
    assert s.counters["overload"] == 2


def test_a_flood_of_new_connected_vehicles_is_capped_and_said_and_passes() -> None:
    core = RecordingCore()
    s = shell(core)
    cap = InputSettings().max_connected
    feed_all(s, now_s=0.0)  # with one real connected vehicle 50 m ahead on the lane
    s.predict(0.0)
    assert s.warn(0.0).output.status is WarningStatus.OK
    most = 0
    for k in range(10_000):  # phantoms 1 to 11 km south, each with a new id
        s.on_v2x(bsm_frame(1_000.0 + k, 10.0, temp_id=(k + 1).to_bytes(4, "big")), 0.1)
        most = max(most, s.connected_tracked)
    assert most <= 2 * cap
    s.on_gnss(bsm_frame(109.0, 12.0), 0.1)
    s.predict(0.1)
    assert s.connected_tracked == cap
    assert s.counters["connected.evicted"] == 10_000 + 1 - cap
    (cv,) = core.connected[-1]  # the real one is among the nearest, and the only one on lane
    assert cv.x_m == pytest.approx(-50.0, abs=0.5)
    cycle = s.warn(0.1)
    assert cycle.output.status is WarningStatus.DEGRADED
    assert f"connected vehicles beyond the {cap}" in cycle.reason
    for t in (0.2, 0.4, 0.6, 0.8):  # the phantoms stop: they expire, the warner recovers
        feed_all(s, now_s=t)
        s.predict(t)
    assert s.connected_tracked == 1
    assert s.warn(0.8).output.status is WarningStatus.OK
