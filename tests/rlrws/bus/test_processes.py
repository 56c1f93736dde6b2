"""Real processes on the bus: the demo node started as subprocesses, stopped by SIGTERM."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Iterator
from pathlib import Path

import psutil
import pytest

from rlrws.bus import keys
from rlrws.bus.config import BusSettings
from rlrws.bus.coordinator import (
    AckTimeoutError,
    LockstepCoordinator,
    NodeDiedError,
    NodeStalledError,
    ProcessState,
)
from rlrws.bus.demo import DemoSettings
from rlrws.bus.envelope import Envelope
from rlrws.bus.link import LinkSettings
from rlrws.bus.node import Node, NodeSettings, Publisher

pytestmark = [pytest.mark.timeout(60), pytest.mark.processes]


def _start(tmp_path: Path, settings: DemoSettings) -> subprocess.Popen[bytes]:
    config = tmp_path / f"{settings.node.name}.json"
    config.write_text(settings.model_dump_json())
    return subprocess.Popen(
        [sys.executable, "-m", "rlrws.bus.demo", "--config", str(config)],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
    )


@pytest.fixture
def procs() -> Iterator[list[subprocess.Popen[bytes]]]:
    started: list[subprocess.Popen[bytes]] = []
    yield started
    for proc in started:
        if proc.poll() is None:
            proc.kill()
            proc.wait()


class StatusWatch:
    """Collects the heartbeats of a run from a client node of this process."""

    def __init__(self, bus: BusSettings) -> None:
        self.node = Node(NodeSettings(name="watch", bus=bus))
        self.latest: dict[str, dict[str, object]] = {}
        self.states: dict[str, list[str]] = {}
        self._cv = threading.Condition()
        self.node.subscribe(keys.NODE_STATUS_ALL, self._on_status)
        self.thread = threading.Thread(target=self.node.run, daemon=True)
        self.thread.start()

    def _on_status(self, payload: bytes, _meta: Envelope) -> None:
        body = json.loads(payload)
        with self._cv:
            self.latest[body["name"]] = body
            self.states.setdefault(body["name"], []).append(body["state"])
            self._cv.notify_all()

    def wait_for(self, predicate: object, timeout_s: float = 20.0) -> None:
        assert callable(predicate)
        with self._cv:
            assert self._cv.wait_for(lambda: predicate(self.latest), timeout_s), self.latest

    def close(self) -> None:
        self.node.stop()
        self.thread.join(3)


def _heard(latest: dict[str, dict[str, object]], name: str, other: str) -> int:
    counters = latest.get(name, {}).get("counters", {})
    assert isinstance(counters, dict)
    return int(counters.get(f"heard_{other}", 0))


def test_three_processes_meet_through_the_hub_and_stop_on_sigterm(
    tmp_path: Path, hub: BusSettings, procs: list[subprocess.Popen[bytes]]
) -> None:
    names = ["hub", "alpha", "beta"]
    for name in names:
        bus = hub if name == "hub" else hub.connecting()
        node = NodeSettings(name=name, bus=bus, heartbeat_period_s=0.2)
        procs.append(_start(tmp_path, DemoSettings(node=node, tick_period_s=0.05)))
    time.sleep(0.5)  # the hub must be listening before this process connects
    watch = StatusWatch(hub.connecting())
    try:
        watch.wait_for(
            lambda latest: all(_heard(latest, a, b) > 3 for a in names for b in names if a != b)
        )
        hub_proc, clients = procs[0], procs[1:]
        for proc in clients:
            proc.send_signal(signal.SIGTERM)
        codes = [proc.wait(timeout=10) for proc in clients]
        # the clients said goodbye through the hub, which is still up
        watch.wait_for(lambda latest: latest["alpha"]["state"] == "stopping", 5)
        hub_proc.send_signal(signal.SIGTERM)
        codes.append(hub_proc.wait(timeout=10))
        assert codes == [0, 0, 0], [p.stdout.read() if p.stdout else b"" for p in procs]
    finally:
        watch.close()


def test_demo_node_stops_on_sigint_and_sigterm(
    tmp_path: Path, hub: BusSettings, procs: list[subprocess.Popen[bytes]]
) -> None:
    procs.append(_start(tmp_path, DemoSettings(node=NodeSettings(name="hub", bus=hub))))
    time.sleep(0.5)
    watch = StatusWatch(hub.connecting())
    try:
        node = NodeSettings(name="demo", bus=hub.connecting(), heartbeat_period_s=0.2)
        for sig in (signal.SIGINT, signal.SIGTERM):
            proc = _start(tmp_path, DemoSettings(node=node))
            procs.append(proc)
            watch.wait_for(lambda latest: latest.get("demo", {}).get("state") == "ok")
            proc.send_signal(sig)
            assert proc.wait(timeout=10) == 0
            watch.wait_for(lambda latest: latest["demo"]["state"] == "stopping", 5)
            watch.latest.pop("demo")
    finally:
        watch.close()


def test_a_second_process_of_one_name_refuses_to_start(
    tmp_path: Path, hub: BusSettings, procs: list[subprocess.Popen[bytes]]
) -> None:
    procs.append(_start(tmp_path, DemoSettings(node=NodeSettings(name="hub", bus=hub))))
    time.sleep(0.5)
    watch = StatusWatch(hub.connecting())
    try:
        node = NodeSettings(name="twin", bus=hub.connecting(), heartbeat_period_s=0.2)
        procs.append(_start(tmp_path, DemoSettings(node=node)))
        watch.wait_for(lambda latest: latest.get("twin", {}).get("state") == "ok")
        second = _start(tmp_path, DemoSettings(node=node))
        procs.append(second)
        assert second.wait(timeout=30) == 2
        out = (second.stdout.read() if second.stdout else b"").decode()
        refusal = [line for line in out.splitlines() if "already on run" in line]
        assert len(refusal) == 1 and "Traceback" not in out, out
        assert refusal[0].startswith("demo: a node named 'twin' is already on run")
        assert procs[1].poll() is None  # the first goes on
        assert watch.states["twin"].count("stopping") == 0  # the refused one said nothing
    finally:
        watch.close()


def test_bad_config_file_is_a_clear_error(tmp_path: Path) -> None:
    config = tmp_path / "demo.json"
    config.write_text('{"node": {"name": "x", "bus": {"endpoints": ["tcp/0.0.0.0:1"]}}}')
    proc = subprocess.run(
        [sys.executable, "-m", "rlrws.bus.demo", "--config", str(config)],
        capture_output=True,
        timeout=30,
    )
    assert proc.returncode == 2
    assert b"not allowed" in proc.stderr and b"demo.json" in proc.stderr


def test_lockstep_across_processes_is_exact(
    tmp_path: Path, hub: BusSettings, procs: list[subprocess.Popen[bytes]]
) -> None:
    rig = Node(NodeSettings(name="rig", bus=hub, time_mode="lockstep"))
    try:
        names = ["echo1", "echo2"]
        for i, name in enumerate(names):
            node = NodeSettings(name=name, bus=hub.connecting(), time_mode="lockstep")
            link = LinkSettings(latency_s=0.150 + 0.01 * i)
            procs.append(_start(tmp_path, DemoSettings(node=node, pong_link=link)))
        got: list[tuple[float, Envelope]] = []
        rig.subscribe("demo/*/pong", lambda _p, meta: got.append((rig.clock.now_s(), meta)))
        ping = rig.publisher("demo/ping")
        coordinator = LockstepCoordinator(rig, names)
        coordinator.wait_ready(20)
        for k in range(1, 21):
            ping.put(b"p", created_s=k * 0.1)
            coordinator.advance_to(k * 0.1)
        coordinator.close()
        assert len(got) == 2 * 18
        for now_s, meta in got:
            assert now_s == meta.deliver_at_s
            extra = 0.01 * names.index(meta.publisher)
            assert meta.deliver_at_s == meta.created_s + 0.150 + extra
        for proc in procs:
            proc.send_signal(signal.SIGTERM)
        assert [proc.wait(timeout=10) for proc in procs] == [0, 0]
    finally:
        rig.close()


def test_a_killed_participant_is_detected(
    tmp_path: Path, hub: BusSettings, procs: list[subprocess.Popen[bytes]]
) -> None:
    rig = Node(NodeSettings(name="rig", bus=hub, time_mode="lockstep"))
    try:
        node = NodeSettings(name="doomed", bus=hub.connecting(), time_mode="lockstep")
        procs.append(_start(tmp_path, DemoSettings(node=node)))
        coordinator = LockstepCoordinator(rig, ["doomed"], ack_timeout_s=20)
        coordinator.wait_ready(20)
        coordinator.advance_to(0.1)
        procs[0].kill()
        procs[0].wait()
        with pytest.raises(NodeDiedError, match="doomed"):
            for k in range(2, 10_000):
                coordinator.advance_to(k * 0.1)
        coordinator.close()
    finally:
        rig.close()


def _probe(procs: dict[str, subprocess.Popen[bytes]]) -> Callable[[str], ProcessState]:
    """What the OS says of each child, as the rig tells the coordinator."""

    def state(name: str) -> ProcessState:
        proc = procs[name]
        if proc.poll() is not None:
            return ProcessState.EXITED
        stopped = psutil.Process(proc.pid).status() == psutil.STATUS_STOPPED
        return ProcessState.STOPPED if stopped else ProcessState.RUNNING

    return state


def _advance_until_error(coordinator: LockstepCoordinator, ping: Publisher) -> None:
    for k in range(2, 100_000):
        ping.put(b"p", created_s=k * 0.1)
        coordinator.advance_to(k * 0.1)


def test_a_killed_participant_is_named_dead_when_the_os_says_it_exited(
    tmp_path: Path, hub: BusSettings, procs: list[subprocess.Popen[bytes]]
) -> None:
    rig = Node(NodeSettings(name="rig", bus=hub, time_mode="lockstep"))
    try:
        node = NodeSettings(name="doomed", bus=hub.connecting(), time_mode="lockstep")
        procs.append(_start(tmp_path, DemoSettings(node=node)))
        ping = rig.publisher("demo/ping")
        probe = _probe({"doomed": procs[0]})
        coordinator = LockstepCoordinator(rig, ["doomed"], ack_timeout_s=20, process_state=probe)
        coordinator.wait_ready(20)
        coordinator.advance_to(0.1)
        procs[0].kill()
        procs[0].wait()
        with pytest.raises(NodeDiedError, match=r"\['doomed'\] died \(process exited\)"):
            _advance_until_error(coordinator, ping)
        coordinator.close()
    finally:
        rig.close()


@pytest.mark.parametrize("lease", [False, True], ids=["ack-timeout", "session-lease"])
def test_a_frozen_participant_is_named_stalled_not_dead(
    tmp_path: Path, hub: BusSettings, procs: list[subprocess.Popen[bytes]], lease: bool
) -> None:
    """SIGSTOP a participant. With a short ack timeout the grant it does not answer names it;
    with a long one the router drops its session once the lease is out (about 10 s) and its
    liveliness token goes, as for a dead process: the OS says it is stopped, so it is named
    stalled either way, with the grant it has not answered."""
    rig = Node(NodeSettings(name="rig", bus=hub, time_mode="lockstep"))
    try:
        node = NodeSettings(name="frozen", bus=hub.connecting(), time_mode="lockstep")
        procs.append(_start(tmp_path, DemoSettings(node=node)))
        ping = rig.publisher("demo/ping")
        rig.subscribe("demo/*/pong", lambda _p, _m: None)  # the rig waits for frozen's answers
        coordinator = LockstepCoordinator(
            rig,
            ["frozen"],
            ack_timeout_s=60 if lease else 2,
            process_state=_probe({"frozen": procs[0]}),
        )
        coordinator.wait_ready(20)
        coordinator.advance_to(0.1)
        procs[0].send_signal(signal.SIGSTOP)
        error = AckTimeoutError if not lease else NodeStalledError
        try:
            with pytest.raises(error) as caught:
                _advance_until_error(coordinator, ping)
        finally:
            procs[0].send_signal(signal.SIGCONT)
        message = str(caught.value)
        assert "stalled: frozen has not answered grant #" in message
        assert "process stopped" in message and "died" not in message
        assert ("bus session was dropped" in message) == lease
        coordinator.close()
    finally:
        rig.close()


def test_a_client_stops_cleanly_after_the_hub_is_gone(
    tmp_path: Path, hub: BusSettings, procs: list[subprocess.Popen[bytes]]
) -> None:
    procs.append(_start(tmp_path, DemoSettings(node=NodeSettings(name="hub", bus=hub))))
    time.sleep(0.5)
    client = NodeSettings(name="orphan", bus=hub.connecting(), heartbeat_period_s=0.2)
    procs.append(_start(tmp_path, DemoSettings(node=client)))
    watch = StatusWatch(hub.connecting())
    try:  # SIGTERM before run() installs its handler would kill the process (rc -15)
        watch.wait_for(lambda latest: latest.get("orphan", {}).get("state") == "ok")
    finally:
        watch.close()
    procs[0].kill()
    procs[0].wait()
    time.sleep(0.3)
    procs[1].send_signal(signal.SIGTERM)
    assert procs[1].wait(timeout=10) == 0
