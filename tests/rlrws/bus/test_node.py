"""The node runtime and lockstep coordinator, with nodes in threads of this process."""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Iterator

import pytest

from rlrws.bus import keys
from rlrws.bus.clock import WallClock
from rlrws.bus.config import MAX_PAYLOAD_BYTES, BusSettings, open_session
from rlrws.bus.coordinator import AckTimeoutError, LockstepCoordinator, NodeDiedError
from rlrws.bus.envelope import Envelope
from rlrws.bus.link import LinkSettings
from rlrws.bus.lockstep import LockstepError
from rlrws.bus.node import NameInUseError, Node, NodeSettings, Publisher
from rlrws.bus.rejects import LOG_FIRST


class Run:
    """A rig node (the hub) plus participant nodes running in threads."""

    def __init__(self, hub: BusSettings, time_mode: str = "lockstep") -> None:
        self.hub = hub
        self.mode = time_mode
        self.rig = Node(NodeSettings(name="rig", bus=hub, time_mode=time_mode))
        self.nodes: list[Node] = []
        self.threads: list[threading.Thread] = []

    def node(self, name: str) -> Node:
        node = Node(NodeSettings(name=name, bus=self.hub.connecting(), time_mode=self.mode))
        self.nodes.append(node)
        return node

    def start(self) -> None:
        for node in self.nodes:
            thread = threading.Thread(target=node.run, daemon=True)
            thread.start()
            self.threads.append(thread)

    def close(self) -> None:
        for node in self.nodes:
            node.stop()
        for thread in self.threads:
            thread.join(3)
        self.rig.close()


@pytest.fixture
def run(hub: BusSettings) -> Iterator[Run]:
    the_run = Run(hub)
    yield the_run
    the_run.close()


def _relay_chain(run: Run, air_link: LinkSettings) -> list[tuple[float, Envelope, bytes]]:
    """rig truth -> rsu (air link) -> obu (no delay relay) -> rig; returns what the rig got."""
    rsu, obu = run.node("rsu"), run.node("obu")
    air = rsu.publisher(keys.V2X_AIR, air_link)
    rsu.subscribe(keys.TRUTH_SIGNAL, lambda payload, _meta: air.put(payload))
    relay = obu.publisher(keys.OBU_V2X)
    obu.subscribe(keys.V2X_AIR, lambda payload, _meta: relay.put(payload))
    got: list[tuple[float, Envelope, bytes]] = []
    run.rig.subscribe(keys.OBU_V2X, lambda p, meta: got.append((run.rig.clock.now_s(), meta, p)))
    truth = run.rig.publisher(keys.TRUTH_SIGNAL)
    run.start()
    coordinator = LockstepCoordinator(run.rig, ["rsu", "obu"])
    coordinator.wait_ready(10)
    for k in range(1, 41):
        truth.put(str(k).encode(), created_s=k * 0.1)
        coordinator.advance_to(k * 0.1)
    coordinator.close()
    return got


def test_lockstep_latency_is_exact_through_a_zero_delay_relay(run: Run) -> None:
    got = _relay_chain(run, LinkSettings(latency_s=0.150))
    assert len(got) == 38  # truth after t=3.85 is still on the air link at t=4.0
    for now_s, meta, payload in got:
        sent_s = int(payload) * 0.1
        assert meta.created_s == sent_s + 0.150  # the obu relayed at its delivery time
        assert now_s == meta.deliver_at_s == sent_s + 0.150
    assert [m.seq for _, m, _ in got] == list(range(38))


def test_lockstep_pipelines_the_relay_chain_with_its_link_delays(run: Run) -> None:
    rsu, obu = run.node("rsu"), run.node("obu")
    air = rsu.publisher(keys.V2X_AIR, LinkSettings(latency_s=0.150))
    rsu.subscribe(keys.TRUTH_SIGNAL, lambda payload, _meta: air.put(payload))
    relay = obu.publisher(keys.OBU_V2X)
    obu.subscribe(keys.V2X_AIR, lambda payload, _meta: relay.put(payload))
    got: list[float] = []
    run.rig.subscribe(keys.OBU_V2X, lambda _p, meta: got.append(meta.deliver_at_s))
    truth = run.rig.publisher(keys.TRUTH_SIGNAL)
    run.start()
    coordinator = LockstepCoordinator(run.rig, ["obu", "rsu"])
    coordinator.wait_ready(10)
    truth.put(b"1", created_s=0.1)
    coordinator.advance_to(0.1)  # first acks: subscriptions and publishers become known
    assert coordinator.dependency_graph() == {
        "obu": {"rig": 0.0, "rsu": 0.150},
        "rsu": {"rig": 0.0},
    }
    before = coordinator.rounds
    for k in range(2, 21):
        truth.put(str(k).encode(), created_s=k * 0.1)
        coordinator.advance_to(k * 0.1, sync=False)
        # the rig hears the obu with no delay and the obu relays from its handler: the rig
        # has everything the obu delivered by now
        assert got == [pytest.approx(j * 0.1 + 0.150) for j in range(1, k - 1)]
    coordinator.advance_to(2.0)
    coordinator.close()
    assert coordinator.rounds - before <= 3 * 19  # one or two grants per node and step
    assert got == [pytest.approx(k * 0.1 + 0.150) for k in range(1, 19)]


@pytest.mark.parametrize("min_grant_s", [0.0, 0.3])
def test_a_quiet_node_runs_behind_the_rig_until_it_may_send(run: Run, min_grant_s: float) -> None:
    """A node whose handlers never publish sends only from its sending timers: the rig does
    not wait for it in between, and what it computes is the same as in step-by-step runs,
    also when it is granted at least 0.3 s at a time while the rig does not wait for it."""
    warner = run.node("warner")
    heard: list[tuple[float, int]] = []
    out = warner.publisher(keys.WARNER_WARNING)
    warner.subscribe(
        keys.TRUTH_SIGNAL, lambda p, _m: heard.append((warner.clock.now_s(), int(p))), sends=False
    )
    warner.timer(0.2, lambda now_s: heard.append((now_s, -1)), sends=False)
    warner.timer(1.0, lambda now_s: out.put(repr((now_s, len(heard))).encode()))
    got: list[tuple[float, bytes]] = []
    run.rig.subscribe(keys.WARNER_WARNING, lambda p, meta: got.append((meta.deliver_at_s, p)))
    truth = run.rig.publisher(keys.TRUTH_SIGNAL)
    run.start()
    coordinator = LockstepCoordinator(run.rig, ["warner"], min_grant_s=min_grant_s)
    coordinator.wait_ready(10)
    for k in range(1, 36):
        truth.put(str(k).encode(), created_s=k * 0.1)
        coordinator.advance_to(k * 0.1, sync=False)
        # at each full second the warning of that second is there, computed from all input
        assert [t for t, _ in got] == [pytest.approx(float(s)) for s in range(k // 10 + 1)]
    coordinator.advance_to(3.5)
    coordinator.close()
    assert [p for _, p in got] == [
        repr((0.0, 1)).encode(),  # the 0.2 s tick at t=0 came first (timers in order)
        repr((1.0, 16)).encode(),  # ticks at 0..1.0 (6) and truths 1..10
        repr((2.0, 31)).encode(),
        repr((3.0, 46)).encode(),
    ]
    assert heard[-1] == (pytest.approx(3.5), 35)
    # granted at every step (36 rounds), or every third step and at each second (13)
    assert coordinator.rounds <= (36 if min_grant_s == 0 else 13)
    assert coordinator.rounds >= 13


def test_a_timer_that_sends_only_in_some_states_says_so_as_they_change(run: Run) -> None:
    """The warner's prediction timer publishes (an alarm) only while a warning shows a value:
    it says it sends only then. While it does not, the rig runs ahead to the node's next
    sending timer; every message it publishes while it does arrives as ever."""
    node = run.node("warner")
    out = node.publisher(keys.WARNER_WARNING)
    shown = {"on": False}

    def tick(now_s: float) -> None:
        if shown["on"]:
            out.put(f"alarm {now_s:.1f}".encode())

    ticks = node.timer(0.2, tick, sends=False)

    def warn(now_s: float) -> None:
        out.put(f"warning {now_s:.1f}".encode())
        shown["on"] = round(now_s) % 2 == 1  # a value shown from each odd second to the next
        ticks.sends = shown["on"]

    node.timer(1.0, warn)
    got: list[bytes] = []
    run.rig.subscribe(keys.WARNER_WARNING, lambda p, _m: got.append(p))
    run.start()
    coordinator = LockstepCoordinator(run.rig, ["warner"], min_grant_s=0.3)  # as a run's
    coordinator.wait_ready(10)
    rounds = []
    for second in range(4):
        before = coordinator.rounds
        for k in range(1, 11):
            coordinator.advance_to(second + k * 0.1, sync=False)
        rounds.append(coordinator.rounds - before)
    coordinator.advance_to(4.0)
    coordinator.close()
    alarms = [
        f"alarm {s + k * 0.2:.1f}".encode() for s in (1, 3) for k in range(1, 6)
    ]  # the tick at the next second comes before that second's warning (timers in order)
    warnings = [f"warning {s:.1f}".encode() for s in range(5)]
    assert sorted(got) == sorted(alarms + warnings)
    # a quiet second (2): granted 0.3 s at a time up to the next warning; a sending one (1,
    # 3): the rig waits at each of its five ticks (the first second has the start's rounds)
    assert rounds[2] <= 4 < 5 <= min(rounds[1], rounds[3])


def test_a_quiet_handler_that_publishes_is_refused(run: Run) -> None:
    liar = run.node("liar")
    out = liar.publisher(keys.WARNER_WARNING)
    liar.subscribe(keys.TRUTH_SIGNAL, lambda p, _m: out.put(p), sends=False)
    got: list[bytes] = []
    run.rig.subscribe(keys.WARNER_WARNING, lambda p, _m: got.append(p))
    truth = run.rig.publisher(keys.TRUTH_SIGNAL)
    run.start()
    coordinator = LockstepCoordinator(run.rig, ["liar"])
    coordinator.wait_ready(10)
    for k in range(1, 4):
        truth.put(b"x", created_s=k * 0.1)
        coordinator.advance_to(k * 0.1)
    coordinator.close()
    assert got == []
    assert liar.counters["handler_errors"] == 3 and liar.counters["sent"] == 0


def test_lockstep_with_faults_is_reproducible(hub: BusSettings) -> None:
    link = LinkSettings(distribution="normal", jitter_s=0.03, loss_p=0.2, duplicate_p=0.2, seed=3)
    logs = []
    for attempt in range(2):
        run = Run(hub.model_copy(update={"run_id": f"{hub.run_id}-{attempt}"}))
        try:
            logs.append([(t, m.seq, m.deliver_at_s, p) for t, m, p in _relay_chain(run, link)])
        finally:
            run.close()
    assert logs[0] == logs[1]
    assert 15 < len(logs[0]) < 60
    assert all(t == at for t, _, at, _ in logs[0])


def test_timers_run_on_simulated_time_in_order_with_messages(run: Run) -> None:
    node = run.node("ticker")
    events: list[tuple[str, float]] = []
    node.timer(0.2, lambda now_s: events.append(("tick", now_s)), phase_s=0.05)
    node.subscribe(keys.TRUTH_SIGNAL, lambda _p, _m: events.append(("truth", node.clock.now_s())))
    truth = run.rig.publisher(keys.TRUTH_SIGNAL)
    run.start()
    coordinator = LockstepCoordinator(run.rig, ["ticker"])
    coordinator.wait_ready(10)
    for k in range(1, 6):
        truth.put(b"{}", created_s=k * 0.1)
        coordinator.advance_to(k * 0.1)
    coordinator.close()
    assert events == [
        ("tick", 0.05),
        ("truth", 0.1),
        ("truth", 0.2),
        ("tick", 0.05 + 0.2),
        ("truth", 3 * 0.1),
        ("truth", 0.4),
        ("tick", 0.05 + 2 * 0.2),
        ("truth", 0.5),
    ]


def test_a_second_node_of_one_name_refuses_to_start(hub: BusSettings) -> None:
    """Two sessions on one loopback hub, both named "twin": the second refuses to start with
    nothing declared; once the first has gone, the name is free again. The same name on
    another run is another node."""
    with Node(NodeSettings(name="rig", bus=hub)) as rig:
        rig.start()
        first = Node(NodeSettings(name="twin", bus=hub.connecting()))
        first.start()
        second = Node(NodeSettings(name="twin", bus=hub.connecting()))
        with pytest.raises(NameInUseError, match=f"'twin' is already on run '{hub.run_id}'"):
            second.start()
        assert not second._started and second._token is None
        second.close()
        other_run = hub.model_copy(update={"run_id": f"{hub.run_id}-b"}).connecting()
        with Node(NodeSettings(name="twin", bus=other_run)) as elsewhere:
            elsewhere.start()
        first.close()
        deadline = time.monotonic() + 5
        while True:  # the hub forgets the first's token as its session closes
            again = Node(NodeSettings(name="twin", bus=hub.connecting()))
            try:
                again.start()
                break
            except NameInUseError:
                assert time.monotonic() < deadline
                time.sleep(0.1)
            finally:
                again.close()


def test_a_node_that_dies_is_named(run: Run) -> None:
    victim = run.node("victim")
    run.start()
    coordinator = LockstepCoordinator(run.rig, ["victim"], ack_timeout_s=5)
    coordinator.wait_ready(10)
    coordinator.advance_to(0.1)
    victim.stop()
    run.threads[0].join(3)
    with pytest.raises(NodeDiedError, match="victim"):
        for k in range(2, 50):
            coordinator.advance_to(k * 0.1)
            time.sleep(0.05)
    coordinator.close()


def test_a_node_that_does_not_ack_is_named(run: Run) -> None:
    slow = run.node("slow")
    release = threading.Event()
    slow.subscribe(keys.TRUTH_SIGNAL, lambda _p, _m: release.wait(5))
    truth = run.rig.publisher(keys.TRUTH_SIGNAL)
    run.start()
    coordinator = LockstepCoordinator(run.rig, ["slow"], ack_timeout_s=0.3, resend_period_s=0.1)
    coordinator.wait_ready(10)
    truth.put(b"{}", created_s=0.1)
    with pytest.raises(AckTimeoutError, match="slow"):
        coordinator.advance_to(0.1)
    release.set()
    coordinator.close()


def test_missing_participant_is_named(run: Run) -> None:
    coordinator = LockstepCoordinator(run.rig, ["ghost"])
    with pytest.raises(LockstepError, match="ghost"):
        coordinator.wait_ready(0.3)
    coordinator.close()


def test_garbage_and_failing_handlers_do_not_stop_a_node(hub: BusSettings) -> None:
    run = Run(hub, time_mode="realtime")
    try:
        node = run.node("victim")
        got: list[bytes] = []

        def handler(payload: bytes, _meta: Envelope) -> None:
            if payload == b"boom":
                raise RuntimeError("bad message")
            got.append(payload)

        node.subscribe("demo/x", handler)
        run.start()
        raw = open_session(hub.connecting())
        key = f"{hub.prefix}/demo/x"
        raw.put(key, b"no attachment")
        raw.put(key, b"bad attachment", attachment=b"\x00\x01garbage")
        pub = run.rig.publisher("demo/x")
        time.sleep(0.3)  # let the subscription reach the hub before publishing
        raw.put(key, b"no attachment")
        raw.put(key, b"bad attachment", attachment=b"\x00\x01garbage")
        pub.put(b"boom")
        pub.put(b"fine")
        deadline = time.monotonic() + 5
        while not got and time.monotonic() < deadline:
            time.sleep(0.01)
        raw.close()
        assert got == [b"fine"]
        assert node.counters["malformed"] >= 2
        assert node.counters["handler_errors"] == 1
    finally:
        run.close()


def test_a_flood_of_malformed_samples_is_counted_and_logged_a_few_times(
    hub: BusSettings, caplog: pytest.LogCaptureFixture
) -> None:
    run = Run(hub, time_mode="realtime")
    try:
        node = run.node("victim")
        node.subscribe("demo/x", lambda _p, _m: None)
        run.start()
        raw = open_session(hub.connecting())
        key = f"{hub.prefix}/demo/x"
        time.sleep(0.3)  # let the subscription reach the hub before publishing
        with caplog.at_level(logging.WARNING, logger="rlrws.bus.node"):
            for _ in range(2000):
                raw.put(key, b"bad attachment", attachment=b"\x00\x01garbage")
            deadline = time.monotonic() + 10
            while node.counters["malformed"] < 2000 and time.monotonic() < deadline:
                time.sleep(0.01)
        raw.close()
        assert node.counters["malformed"] > 10 * LOG_FIRST  # (a put may be dropped on the way)
        lines = [r for r in caplog.records if "malformed sample" in r.getMessage()]
        assert LOG_FIRST <= len(lines) <= LOG_FIRST + 2  # a line per 10 s after the first few
    finally:
        run.close()


def test_realtime_link_delivers_not_before_deliver_at(hub: BusSettings) -> None:
    run = Run(hub, time_mode="realtime")
    try:
        receiver = run.node("receiver")
        got: list[tuple[float, Envelope]] = []
        receiver.subscribe("demo/y", lambda _p, meta: got.append((receiver.clock.now_s(), meta)))
        pub = run.rig.publisher("demo/y", LinkSettings(latency_s=0.05))
        run.start()
        time.sleep(0.3)
        for _ in range(5):
            pub.put(b"x")
        deadline = time.monotonic() + 5
        while len(got) < 5 and time.monotonic() < deadline:
            time.sleep(0.01)
        assert [m.seq for _, m in got] == [0, 1, 2, 3, 4]
        for now_s, meta in got:
            assert meta.deliver_at_s == meta.created_s + 0.05
            assert now_s >= meta.deliver_at_s
    finally:
        run.close()


def test_declarations_are_checked(hub: BusSettings) -> None:
    with Node(NodeSettings(name="n", bus=hub)) as node:
        with pytest.raises(ValueError, match="invalid key expression"):
            node.subscribe("a//b", lambda _p, _m: None)
        with pytest.raises(ValueError, match="wildcards"):
            node.publisher("a/*")
        with pytest.raises(ValueError, match="finite"):
            node.publisher("a/b").put(b"x", created_s=float("nan"))
        node.start()
        with pytest.raises(RuntimeError, match="before the node starts"):
            node.timer(0.1, lambda _t: None)
    with pytest.raises(ValueError, match="lockstep node needs a SimClock"):
        Node(NodeSettings(name="m", bus=hub, time_mode="lockstep"), clock=WallClock())


def _ping_pong(
    run: Run, a_to_b: LinkSettings | None
) -> tuple[list[tuple[str, float, int]], dict[str, dict[str, float]] | None]:
    """a answers b and b answers a, each with the count plus one, until 6; the rig starts it.
    Returns (who, when, count) of every answer, in the order they were handled."""
    log: list[tuple[str, float, int]] = []
    a, b = run.node("a"), run.node("b")
    to_b = a.publisher("x/a", a_to_b)
    to_a = b.publisher("x/b")

    def answer(node: Node, out: Publisher) -> None:
        def on(payload: bytes, _meta: Envelope) -> None:
            n = int(payload)
            log.append((node.name, node.clock.now_s(), n))
            if n < 6:
                out.put(str(n + 1).encode())

        node.subscribe("x/b" if node is a else "x/a", on)

    answer(a, to_b)
    answer(b, to_a)
    a.subscribe(keys.TRUTH_SIGNAL, lambda p, _m: to_b.put(p))
    truth = run.rig.publisher(keys.TRUTH_SIGNAL)
    run.start()
    coordinator = LockstepCoordinator(run.rig, ["a", "b"])
    coordinator.wait_ready(10)
    coordinator.advance_to(0.1)
    truth.put(b"1", created_s=0.2)
    for k in range(2, 8):
        coordinator.advance_to(round(k * 0.1, 9), sync=False)
    coordinator.advance_to(0.7)
    graph = coordinator.dependency_graph()
    coordinator.close()
    return log, graph


def test_a_zero_delay_cycle_runs_event_by_event_exactly(run: Run) -> None:
    log, graph = _ping_pong(run, None)
    assert graph is None  # no order exists: every round goes to all, instant by instant
    assert log == [
        ("b", 0.2, 1),
        ("a", 0.2, 2),
        ("b", 0.2, 3),
        ("a", 0.2, 4),
        ("b", 0.2, 5),
        ("a", 0.2, 6),
    ]


def test_a_cycle_with_a_delay_on_one_link_is_pipelined_exactly(run: Run) -> None:
    log, graph = _ping_pong(run, LinkSettings(latency_s=0.05))
    assert graph == {"a": {"rig": 0.0, "b": 0.0}, "b": {"rig": 0.0, "a": 0.05}}
    # each answer of a takes 0.05 s to reach b; b answers at once
    answers = [("b", 1), ("a", 2), ("b", 3), ("a", 4), ("b", 5), ("a", 6)]
    assert [(who, n) for who, _t, n in log] == answers
    assert [t for _w, t, _n in log] == pytest.approx([0.25, 0.25, 0.30, 0.30, 0.35, 0.35])


def test_a_quiet_handler_does_not_gag_other_threads(hub: BusSettings) -> None:
    """The refusal is for the handler's own thread: the realtime rig's main loop publishes
    truth while its node's thread runs the (quiet) warning handler."""
    run = Run(hub, time_mode="realtime")
    try:
        node = run.node("rig2")
        inside, release = threading.Event(), threading.Event()

        def slow_quiet(_payload: bytes, _meta: Envelope) -> None:
            inside.set()
            release.wait(5)

        node.subscribe(keys.WARNER_WARNING, slow_quiet, sends=False)
        out = node.publisher(keys.TRUTH_SIGNAL)
        got: list[bytes] = []
        run.rig.subscribe(keys.TRUTH_SIGNAL, lambda p, _m: got.append(p))
        warning = run.rig.publisher(keys.WARNER_WARNING)
        rig_thread = threading.Thread(target=run.rig.run, daemon=True)
        rig_thread.start()
        run.start()
        deadline = time.monotonic() + 10
        while not inside.is_set():
            warning.put(b"{}")
            assert time.monotonic() < deadline
            inside.wait(0.1)
        out.put(b"from the main thread")  # while the quiet handler runs in the node's thread
        release.set()
        while not got and time.monotonic() < deadline:
            time.sleep(0.02)
        assert got == [b"from the main thread"]
        assert node.counters["handler_errors"] == 0
    finally:
        run.rig.stop()
        run.close()


def test_a_payload_over_the_bus_limit_is_refused_by_name(hub: BusSettings) -> None:
    with Node(NodeSettings(name="big", bus=hub)) as node:
        pub = node.publisher("demo/big")
        assert pub.put(b"x" * MAX_PAYLOAD_BYTES, created_s=0.0) == 0
        with pytest.raises(ValueError, match=r"demo/big.*over the bus limit"):
            pub.put(b"x" * (MAX_PAYLOAD_BYTES + 1), created_s=0.0)


@pytest.mark.parametrize("direct", [True, False])
def test_direct_callbacks_run_in_zenohs_own_thread(hub: BusSettings, direct: bool) -> None:
    """zenoh-python's default runs a callback in a Python thread of its own per subscriber
    (one more wake-up per message); the node's callbacks run in the receiving thread."""
    import zenoh

    from rlrws.bus.node import direct_callback

    router, client = open_session(hub), open_session(hub.connecting())
    names: list[str] = []
    got = threading.Event()

    def on_sample(_sample: zenoh.Sample) -> None:
        names.append(threading.current_thread().name)
        got.set()

    handler = direct_callback(on_sample) if direct else on_sample
    try:
        client.declare_subscriber(f"{hub.prefix}/t", handler)
        deadline = time.monotonic() + 5.0
        while not got.is_set() and time.monotonic() < deadline:
            router.put(f"{hub.prefix}/t", b"x")
            got.wait(0.05)
    finally:
        client.close()
        router.close()
    assert names
    assert ("pyo3-closure" in names[0]) is not direct


def test_heartbeats_say_whether_the_node_is_ready_and_garbage_is_counted(
    hub: BusSettings,
) -> None:
    run = Run(hub, time_mode="realtime")
    try:
        seen: list[tuple[str, bool]] = []
        run.rig.watch_status(lambda hb: seen.append((hb.name, hb.ready)))
        node = run.node("slow")
        node.set_ready(False)
        run.start()
        raw = open_session(hub.connecting())
        time.sleep(0.3)  # the subscription reaches the hub
        raw.put(f"{hub.prefix}/node/bogus/status", b"{not json")
        raw.put(f"{hub.prefix}/node/bogus/status", b'{"name": "bogus"}')  # no state
        deadline = time.monotonic() + 5
        while ("slow", False) not in seen and time.monotonic() < deadline:
            time.sleep(0.01)
        node.set_ready(True)
        while ("slow", True) not in seen and time.monotonic() < deadline:
            time.sleep(0.01)
        raw.close()
        ours = [ready for name, ready in seen if name == "slow"]
        assert ours[0] is False and ours[-1] is True
        assert all(name == "slow" for name, _ in seen)
        assert run.rig.counters["malformed"] == 2
    finally:
        run.close()


@pytest.mark.parametrize("cycle", [False, True])
def test_a_zero_delay_input_is_handled_before_a_timer_of_the_same_instant(
    run: Run, cycle: bool
) -> None:
    """A sensor's reading at t reaches a consumer with no delay; the consumer's sending timer
    at t uses it (messages before timers at equal times), whether the coordinator pipelines
    or, because the consumer and a listener declare zero-delay links to each other (as a
    warner and a shadow warner on the vehicle CAN), goes event by event: adding a node that
    never sends to the consumer does not change what it computes."""
    sensor, consumer = run.node("sensor"), run.node("consumer")
    reading = sensor.publisher("x/reading")
    sensor.timer(0.1, lambda now_s: reading.put(str(round(now_s * 10)).encode()))
    heard: list[int] = []
    consumer.subscribe("x/reading", lambda p, _m: heard.append(int(p)), sends=False)
    out = consumer.publisher("x/out")
    consumer.timer(0.5, lambda now_s: out.put(repr((now_s, heard[-1:])).encode()))
    names = ["sensor", "consumer"]
    if cycle:
        listener = run.node("listener")
        listener.publisher("x/listener")  # declared, never used
        listener.subscribe("x/out", lambda _p, _m: None, sends=False)
        consumer.subscribe("x/listener", lambda _p, _m: None, sends=False)
        names.append("listener")
    got: list[bytes] = []
    run.rig.subscribe("x/out", lambda p, _m: got.append(p), sends=False)
    run.start()
    coordinator = LockstepCoordinator(run.rig, names)
    coordinator.wait_ready(10)
    for k in range(21):
        coordinator.advance_to(round(k * 0.1, 9), sync=False)
    graph = coordinator.dependency_graph()
    coordinator.advance_to(2.0)
    coordinator.close()
    assert (graph is None) == cycle
    assert got == [
        repr((0.0, [])).encode(),  # the first round: no one's links are known yet
        *(repr((s / 2, [5 * s])).encode() for s in range(1, 5)),
    ]


def test_a_listener_behind_a_quiet_node_is_granted_up_to_its_next_send(run: Run) -> None:
    """A warner is quiet until its next warning (the bound it gives is 1 ns short of it); a
    shadow warner hears it and sends its own warning at the same instant. Once the warner has
    finished that instant, the shadow is granted the last nanosecond and the rig gets both."""
    warner, shadow = run.node("warner"), run.node("shadow")
    frame = warner.publisher("x/can")
    warning = warner.publisher("x/warning")
    warner.subscribe(keys.TRUTH_SIGNAL, lambda _p, _m: None, sends=False)
    warner.timer(1.0, lambda now_s: (frame.put(b"f"), warning.put(repr(now_s).encode())))
    shadow_warning = shadow.publisher("x/shadow")
    shadow.subscribe("x/can", lambda _p, _m: None, sends=False)
    shadow.timer(1.0, lambda now_s: shadow_warning.put(repr(now_s).encode()))
    got: list[tuple[str, float]] = []
    for key in ("x/warning", "x/shadow"):
        run.rig.subscribe(key, lambda _p, m: got.append((m.key, m.deliver_at_s)), sends=False)
    truth = run.rig.publisher(keys.TRUTH_SIGNAL)
    run.start()
    coordinator = LockstepCoordinator(run.rig, ["warner", "shadow"], ack_timeout_s=3)
    coordinator.wait_ready(10)
    for k in range(21):
        truth.put(str(k).encode(), created_s=k * 0.1)
        coordinator.advance_to(round(k * 0.1, 9), sync=False)
    coordinator.close()
    assert coordinator.dependency_graph() == {
        "warner": {"rig": 0.0},
        "shadow": {"rig": 0.0, "warner": 0.0},
    }
    assert sorted(got) == [(key, float(s)) for key in ("x/shadow", "x/warning") for s in range(3)]


def _rig_chain(run: Run, sync: bool) -> tuple[list[tuple[str, float, bytes]], int]:
    """The rig's topology: rsu (quiet, a tick every 0.1 s, 0.150 s air link) -> obu (relays
    at once, a frame every 0.05 s) -> warner (quiet, a warning every 0.2 s) -> rig, stepped
    at 0.1 s as the rig does; what the rig got and the grants it took."""
    rsu, obu, warner = run.node("rsu"), run.node("obu"), run.node("warner")
    air = rsu.publisher(keys.V2X_AIR, LinkSettings(latency_s=0.150))
    rsu.subscribe(keys.TRUTH_SIGNAL, lambda _p, _m: None, sends=False)
    rsu.timer(0.1, lambda now_s: air.put(repr(now_s).encode()))
    relay, frame = obu.publisher(keys.OBU_V2X), obu.publisher("can/vehicle")
    obu.subscribe(keys.V2X_AIR, lambda payload, _meta: relay.put(payload))
    obu.timer(0.05, lambda now_s: frame.put(repr(now_s).encode()))
    heard: list[bytes] = []
    warning = warner.publisher(keys.WARNER_WARNING)
    warner.subscribe(keys.OBU_V2X, lambda p, _m: heard.append(p), sends=False)
    warner.subscribe("can/vehicle", lambda p, _m: heard.append(p), sends=False)
    warner.timer(0.2, lambda now_s: warning.put(repr((now_s, len(heard), heard[-1:])).encode()))
    got: list[tuple[str, float, bytes]] = []
    run.rig.subscribe(keys.WARNER_WARNING, lambda p, m: got.append((m.key, m.deliver_at_s, p)))
    truth = run.rig.publisher(keys.TRUTH_SIGNAL)
    run.start()
    coordinator = LockstepCoordinator(run.rig, ["rsu", "obu", "warner"], min_grant_s=0.3)
    coordinator.wait_ready(10)
    for k in range(1, 41):
        t_s = round(k * 0.1, 9)  # as SUMO's clock: 1.2, where the warner's tick is 6 * 0.2
        truth.put(str(k).encode(), created_s=t_s)
        coordinator.advance_to(t_s, sync=sync)
        assert [d for _, d, _ in got] == [j * 0.2 for j in range(21) if j * 0.2 <= t_s]
    coordinator.advance_to(4.0)
    coordinator.close()
    return got, coordinator.rounds


def test_the_rig_waits_for_a_timer_once_and_only_for_whom_it_needs(hub: BusSettings) -> None:
    """A warner tick one ulp after a step (6 * 0.2 = 1.2000000000000002) is waited for at the
    next step alone (the quiet bound is the float just below it, not 1 ns), and the rsu,
    whose quiet bound covers the next 0.25 s, is not granted at every tick: fewer grants
    than step-by-step, the same warnings."""
    runs = []
    for sync in (True, False):
        the_run = Run(hub)
        try:
            runs.append(_rig_chain(the_run, sync))
        finally:
            the_run.close()
    (reference, step_rounds), (got, rounds) = runs
    assert got == reference and len(got) == 21
    # obu and warner at each of the 20 ticks, rsu at about every other, the first rounds: 59
    # as measured (87 with a 1 ns margin and everyone granted as far as possible while the rig
    # waits); acks arriving late under load may add a few, so the bound sits between the two
    assert rounds < 80
    assert step_rounds >= 3 * 40  # everyone at every step
