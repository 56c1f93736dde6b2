"""Benchmark of the bus: realtime link-delay accuracy and lockstep round cost.

`python -m rlrws.bus.bench` prints JSON. The realtime error is the receiver's wall clock at the
handler minus the message's deliver_at_s: emulated delay error plus Zenoh transport plus Python
scheduling, which is what a realtime HIL run sees.

Each bench has a bus as a run has (`bench_bus`): a hub process of its own
(`python -m rlrws.bus.hub`) with fresh credentials and the access control of the bench's
nodes (`rlrws.bus.access`), every node a client with its credentials file. `--no-auth` (an
explicit flag, as the hub's) measures the same on a hub that authenticates nobody.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Callable, Iterator, Mapping
from contextlib import contextmanager
from pathlib import Path

import numpy as np

from rlrws.bus import keys
from rlrws.bus.access import HUB, HUB_MODULE, AccessPolicy, UserAccess, write_run_credentials
from rlrws.bus.config import BusSettings, free_port
from rlrws.bus.coordinator import LockstepCoordinator
from rlrws.bus.demo import DemoSettings
from rlrws.bus.envelope import Envelope
from rlrws.bus.link import DEFAULT_LATENCY_S, LinkSettings
from rlrws.bus.node import Node, NodeSettings
from rlrws.bus.process_exit import PARENT_ENV
from rlrws.common.input_errors import OneLineParser


@contextmanager
def bench_bus(
    name: str, users: Mapping[str, UserAccess], clock: str | None, *, auth: bool = True
) -> Iterator[Callable[[str], BusSettings]]:
    """A hub process of the bench's own on a free loopback port; yields each node's bus
    settings by the node's name. With `auth`, as a run's: fresh credentials for `users`
    (`write_run_credentials`, in a private temporary directory) and their access control
    (`clock`: the node that grants lockstep time); without, a `--no-auth` hub. The hub is
    stopped and the credentials removed on the way out."""
    run_id, port = f"{name}-{free_port()}", free_port()
    with tempfile.TemporaryDirectory(prefix="rlrws-bench-") as tmp:
        files: dict[str, Path] = {}
        access = ["--no-auth"]
        if auth:
            policy = AccessPolicy(run_id=run_id, users=dict(users), clock=clock)
            files = write_run_credentials(policy, Path(tmp) / "credentials")
            access = ["--access", str(files[HUB])]
        argv = [sys.executable, "-m", HUB_MODULE, "--run-id", run_id, "--port", str(port)]
        env = {**os.environ, PARENT_ENV: str(os.getpid())}  # a killed bench leaves no hub
        hub = subprocess.Popen([*argv, *access], stdout=subprocess.DEVNULL, env=env)
        bus = BusSettings(run_id=run_id, endpoints=[f"tcp/127.0.0.1:{port}"])
        try:
            yield lambda node: bus.model_copy(update={"credentials_file": files.get(node)})
        finally:
            hub.send_signal(signal.SIGTERM)
            hub.wait(10)


ECHO_ACCESS = {
    "bench": UserAccess(publishes=("demo/ping",), subscribes=("demo/echo/pong",)),
    "echo": UserAccess(
        publishes=("demo/echo/tick", "demo/echo/pong"), subscribes=("demo/*/tick", "demo/ping")
    ),
}
"""The realtime bench's nodes: this process pings, the demo node `echo` answers."""
CHAIN_ACCESS = {
    "rig": UserAccess(
        publishes=(keys.TRUTH_SIGNAL,),
        subscribes=(keys.NODE_STATUS_ALL, keys.CLOCK_ACK_ALL),
        watches=(keys.NODE_ALIVE_ALL,),
    ),
    "rsu": UserAccess(publishes=(keys.V2X_AIR,), subscribes=(keys.TRUTH_SIGNAL,)),
    "obu": UserAccess(publishes=(keys.OBU_V2X,), subscribes=(keys.V2X_AIR,)),
}
"""The lockstep bench's nodes: the rig grants time to a relay of two."""


def realtime_latency_errors_ms(
    n_messages: int = 400,
    period_s: float = 0.01,
    latency_s: float = DEFAULT_LATENCY_S,
    *,
    auth: bool = True,
) -> np.ndarray:
    """Errors in ms of a `latency_s` link from a demo node in its own process to this one,
    through the bench's hub (`bench_bus`).

    This process pings every `period_s`; the demo node answers each ping through the link;
    the error of a pong is this process's clock at the handler minus the pong's deliver_at_s.
    """
    with bench_bus("bench-rt", ECHO_ACCESS, None, auth=auth) as bus:
        return _echo_errors_ms(bus, n_messages, period_s, latency_s)


def _echo_errors_ms(
    bus: Callable[[str], BusSettings], n_messages: int, period_s: float, latency_s: float
) -> np.ndarray:
    epoch = time.time()
    here = Node(NodeSettings(name="bench", bus=bus("bench"), epoch_unix_s=epoch))
    errors: list[float] = []
    done = threading.Event()

    def on_pong(_payload: bytes, meta: Envelope) -> None:
        errors.append((here.clock.now_s() - meta.deliver_at_s) * 1000)
        if len(errors) >= n_messages:
            done.set()

    here.subscribe("demo/echo/pong", on_pong)
    ping = here.publisher("demo/ping")
    echo = DemoSettings(
        node=NodeSettings(name="echo", bus=bus("echo"), epoch_unix_s=epoch),
        tick_period_s=1.0,
        pong_link=LinkSettings(latency_s=latency_s),
    )
    with tempfile.TemporaryDirectory() as tmp:
        config = Path(tmp) / "echo.json"
        config.write_text(echo.model_dump_json())
        proc = subprocess.Popen([sys.executable, "-m", "rlrws.bus.demo", "--config", str(config)])
        thread = threading.Thread(target=here.run, daemon=True)
        thread.start()
        try:
            deadline = time.monotonic() + 20
            while not errors and time.monotonic() < deadline:  # until the echo is up
                ping.put(b"warm-up")
                time.sleep(0.05)
            time.sleep(latency_s + 0.05)
            errors.clear()
            for _ in range(n_messages):
                ping.put(b"ping")
                time.sleep(period_s)
            done.wait(latency_s + 5)
        finally:
            proc.send_signal(signal.SIGTERM)
            proc.wait(10)
            here.stop()
            thread.join(3)
    if not errors:
        raise RuntimeError("realtime bench: no pong reached this process")
    return np.array(errors)


def lockstep_step_ms(n_steps: int = 200, *, auth: bool = True) -> tuple[float, float]:
    """Mean wall ms per 0.1 s step and rounds per step for a rig + 2 nodes relaying, through
    the bench's hub (`bench_bus`)."""
    with bench_bus("bench-ls", CHAIN_ACCESS, "rig", auth=auth) as bus:
        return _chain_step_ms(bus, n_steps)


def _chain_step_ms(bus: Callable[[str], BusSettings], n_steps: int) -> tuple[float, float]:
    rig, rsu, obu = (
        Node(NodeSettings(name=name, bus=bus(name), time_mode="lockstep"))
        for name in ("rig", "rsu", "obu")
    )
    air = rsu.publisher(keys.V2X_AIR, LinkSettings())
    rsu.subscribe(keys.TRUTH_SIGNAL, lambda payload, _meta: air.put(payload))
    relay = obu.publisher(keys.OBU_V2X)
    obu.subscribe(keys.V2X_AIR, lambda payload, _meta: relay.put(payload))
    truth = rig.publisher(keys.TRUTH_SIGNAL)
    threads = [threading.Thread(target=n.run, daemon=True) for n in (rsu, obu)]
    for thread in threads:
        thread.start()
    coordinator = LockstepCoordinator(rig, ["rsu", "obu"])
    coordinator.wait_ready(10)
    start = time.perf_counter()
    for k in range(1, n_steps + 1):
        truth.put(b"{}", created_s=k * 0.1)
        coordinator.advance_to(k * 0.1)
    elapsed_ms = (time.perf_counter() - start) * 1000
    for node in (rsu, obu):
        node.stop()
    for thread in threads:
        thread.join(3)
    coordinator.close()
    rig.close()
    return elapsed_ms / n_steps, coordinator.rounds / n_steps


def run_bus_bench(*, auth: bool = True) -> dict[str, float]:
    """The bus numbers the rig's benchmark reports (`auth` False: on a hub without
    authentication or access control)."""
    errors = realtime_latency_errors_ms(auth=auth)
    step_ms, rounds = lockstep_step_ms(auth=auth)
    return {
        "realtime_latency_error_ms_p50": float(np.percentile(errors, 50)),
        "realtime_latency_error_ms_p99": float(np.percentile(np.abs(errors), 99)),
        "realtime_latency_error_ms_max": float(np.max(np.abs(errors))),
        "realtime_messages": float(len(errors)),
        "realtime_latency_s": DEFAULT_LATENCY_S,
        "lockstep_wall_ms_per_step": step_ms,
        "lockstep_rounds_per_step": rounds,
    }


def main(argv: list[str] | None = None) -> None:
    parser = OneLineParser(prog="python -m rlrws.bus.bench", description=__doc__)
    parser.add_argument(
        "--no-auth",
        action="store_true",
        help="a hub that authenticates nobody (bench only: the cost of authentication)",
    )
    args = parser.parse_args(argv)
    print(json.dumps(run_bus_bench(auth=not args.no_auth), indent=2))


if __name__ == "__main__":
    main()
