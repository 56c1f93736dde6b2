"""A lockstep node's batches (`NodeSettings.lockstep_batches`): the same messages as single
samples, fewer samples; a malformed batch is refused whole."""

from __future__ import annotations

import threading
import time
from collections.abc import Callable

import pytest
import zenoh

from rlrws.bus.config import BusSettings, open_session
from rlrws.bus.coordinator import LockstepCoordinator
from rlrws.bus.envelope import Envelope, decode_sample, encode, encode_batch
from rlrws.bus.link import LinkSettings
from rlrws.bus.node import BATCH_MAX_BYTES, Node, NodeSettings
from rlrws.messages.faults import FaultSpec

# loss, duplicates, reordering, jitter and a windowed loss burst: every fault draws per message
FAULTY = LinkSettings(
    latency_s=0.05,
    distribution="uniform",
    jitter_s=0.02,
    loss_p=0.2,
    duplicate_p=0.2,
    reorder_p=0.2,
    reorder_delay_s=0.07,
    seed=5,
    faults=(
        FaultSpec(kind="link-loss", start_s=1.0, duration_s=0.5, seed=2, params={"loss_p": 0.5}),
    ),
)
Seen = tuple[str, str, int, float, float, bytes]


def _seen(meta: Envelope, payload: bytes) -> Seen:
    return (meta.publisher, meta.key, meta.seq, meta.created_s, meta.deliver_at_s, payload)


def _run(hub: BusSettings, batches: bool) -> tuple[list[tuple[float, Seen]], list[Seen], int]:
    """A 50 Hz sender through FAULTY to the rig (lockstep, 0.1 s steps) and a realtime
    observer of everything (as the recorder): what the rig ran at which time, what the
    observer got, and how many samples went on the sender's key."""
    bus = hub.connecting()
    rig = Node(NodeSettings(name="rig", bus=hub, time_mode="lockstep"))
    can = Node(NodeSettings(name="can", bus=bus, time_mode="lockstep", lockstep_batches=batches))
    observer = Node(NodeSettings(name="observer", bus=bus))
    frames = can.publisher("can/vehicle", FAULTY)
    count = iter(range(10_000))
    can.timer(0.02, lambda now_s: frames.put(str(next(count)).encode(), created_s=now_s))
    ran: list[tuple[float, Seen]] = []
    rig.subscribe("can/vehicle", lambda p, meta: ran.append((rig.clock.now_s(), _seen(meta, p))))
    observed: list[Seen] = []
    observer.subscribe("can/**", lambda p, meta: observed.append(_seen(meta, p)))
    samples = [0]

    def count_sample(_sample: zenoh.Sample) -> None:
        samples[0] += 1

    raw = open_session(bus)
    watch = raw.declare_subscriber(f"{hub.prefix}/can/vehicle", count_sample)
    threads = [threading.Thread(target=n.run, daemon=True) for n in (can, observer)]
    for thread in threads:
        thread.start()
    coordinator = LockstepCoordinator(rig, ["can"])
    try:
        coordinator.wait_ready(10, observers=["observer"])
        time.sleep(0.3)  # the observer's subscription reaches the hub
        for k in range(1, 31):
            coordinator.advance_to(k * 0.1)
        _wait_for(lambda: len(observed) >= can.counters["sent"])
    finally:
        coordinator.close()
        for node in (can, observer):
            node.stop()
        for thread in threads:
            thread.join(3)
        watch.undeclare()
        raw.close()
        rig.close()
    return ran, observed, samples[0]


def _wait_for(done: Callable[[], bool], timeout_s: float = 5.0) -> None:
    deadline = time.monotonic() + timeout_s
    while not done() and time.monotonic() < deadline:
        time.sleep(0.01)


def test_batches_carry_exactly_the_messages_of_single_samples(hub: BusSettings) -> None:
    single = _run(hub.model_copy(update={"run_id": f"{hub.run_id}-single"}), batches=False)
    batched = _run(hub.model_copy(update={"run_id": f"{hub.run_id}-batched"}), batches=True)
    ran, observed, samples = batched
    # the same messages (seq, times, payload: losses, duplicates, reordering as drawn per
    # message), run at the same instants in the same order, and observed in the order put
    assert ran == single[0]
    assert observed == single[1]
    assert len(ran) > 100
    assert all(t == seen[4] for t, seen in ran)  # run at its deliver_at_s, exactly
    assert {seen[2] for _, seen in ran} != set(range(150))  # some were lost...
    assert len({seen[2] for _, seen in ran}) < len(ran)  # ...and some duplicated
    # one sample per message before, far fewer with batches (5 frames per 0.1 s grant)
    assert single[2] == len(single[1])
    assert samples < len(observed) / 2


def _victim(hub: BusSettings) -> tuple[Node, list[bytes], threading.Thread]:
    node = Node(NodeSettings(name="victim", bus=hub.connecting()))
    got: list[bytes] = []
    node.subscribe("demo/x", lambda p, _m: got.append(p))
    thread = threading.Thread(target=node.run, daemon=True)
    thread.start()
    return node, got, thread


_TWO = [Envelope("w", 0, 0.0, 0.0), Envelope("w", 1, 0.0, 0.0)]
_SHORT = (encode_batch(_TWO, [b"a", b"b"])[0], b"a")  # a byte short of what it says
_EARLY = encode_batch([_TWO[0], Envelope("w", 1, 1.0, 0.5)], [b"a", b"b"])  # delivered early


@pytest.mark.parametrize(("attachment", "payload"), [_SHORT, _EARLY], ids=["short", "early"])
def test_a_malformed_batch_is_counted_and_nothing_of_it_handled(
    hub: BusSettings, attachment: bytes, payload: bytes
) -> None:
    raw = open_session(hub)  # the hub, and the sender of the bad batch
    node, got, thread = _victim(hub)
    try:
        time.sleep(0.3)  # the subscription reaches the hub
        key = f"{hub.prefix}/demo/x"
        raw.put(key, payload, attachment=attachment)
        good = encode_batch([Envelope("w", 2, 0.0, 0.0), Envelope("w", 3, 0.0, 0.0)], [b"c", b"d"])
        raw.put(key, good[1], attachment=good[0])
        raw.put(key, b"e", attachment=encode(Envelope("w", 4, 0.0, 0.0)))
        _wait_for(lambda: len(got) >= 3)
        assert got == [b"c", b"d", b"e"]  # the node goes on, the bad batch left no message
        assert node.counters["malformed"] == 1
    finally:
        raw.close()
        node.stop()
        thread.join(3)


def test_a_batch_holds_no_more_than_the_bus_carries(hub: BusSettings) -> None:
    """Messages that together pass a batch's limit go in several samples, in order."""
    node = Node(NodeSettings(name="big", bus=hub, time_mode="lockstep", lockstep_batches=True))
    samples: list[list[tuple[Envelope, bytes]]] = []

    def keep(sample: zenoh.Sample) -> None:
        attachment = sample.attachment.to_bytes() if sample.attachment is not None else None
        samples.append(decode_sample(attachment, sample.payload.to_bytes()))

    raw = open_session(hub.connecting())
    watch = raw.declare_subscriber(f"{hub.prefix}/demo/big", keep)
    try:
        pub = node.publisher("demo/big")
        time.sleep(0.3)
        for i in range(5):
            pub.put(bytes([i]) * (BATCH_MAX_BYTES // 2 - 200), created_s=0.0)
        assert node.take_sent()[0] == {"demo/big": 5}
        _wait_for(lambda: sum(map(len, samples)) >= 5)
        assert [len(s) for s in samples] == [2, 2, 1]
        assert [p[0] for s in samples for _, p in s] == [0, 1, 2, 3, 4]
    finally:
        watch.undeclare()
        raw.close()
        node.close()
