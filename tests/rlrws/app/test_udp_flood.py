"""A flood on the field port: 100k datagrams in 5 s (junk and current SPaTs, in bursts of
1000) from another process to a warner's UDP listener, the warner running in this process
beside a hub.

What is asserted is what the design guarantees at any machine speed: the warning cycles go on
(at least 3 warnings in the flood's 5 s, no gap over 2.5 s: the warner's period is 1 s, each
poll reads at most `max_datagrams_per_poll` datagrams and leaves the rest to the kernel), what
the kernel dropped is read and counted (`v2x_udp.kernel_dropped`: bursts of 1000 overflow any
receive buffer a 64-datagram poll drains), every datagram is read or counted as dropped, and
every warning of a cycle in which datagrams were dropped is `degraded` and says so
(`overload: N lost on v2x_udp ...`), counted (`overload`). How many are dropped depends on the
machine and is only reported.
"""

from __future__ import annotations

import json
import socket
import subprocess
import sys
import threading
import time
from datetime import UTC, datetime
from typing import Any

import pytest

from rlrws.app.main import build
from rlrws.app.settings import WarnerAppSettings
from rlrws.bus import BusSettings, Node, NodeSettings, keys
from rlrws.bus.config import free_port
from rlrws.j2735 import encode_frame
from rlrws.j2735.examples import rig_spat

pytestmark = [pytest.mark.processes, pytest.mark.timeout(180)]

DATAGRAMS, FLOOD_S, BURST = 100_000, 5.0, 1000
MAX_GAP_S = 2.5  # the warning period is 1 s
MIN_WARNINGS_IN_FLOOD = 3
WAIT_S = 60.0  # generous: two shared cores

FLOODER = """
import socket, sys, time
port, total, burst = (int(a) for a in sys.argv[1:4])
seconds = float(sys.argv[4])
spat = bytes.fromhex(sys.argv[5])
sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
start, sent = time.monotonic(), 0
for k in range(total // burst):
    time.sleep(max(0.0, start + k * seconds * burst / total - time.monotonic()))
    for i in range(burst):
        body = spat if i % 2 else b"junk %d" % (sent,)
        try:
            sock.sendto(body, ("127.0.0.1", port))
            sent += 1
        except OSError:
            pass
print(sent)
"""


def _free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
        sock.bind(("127.0.0.1", 0))
        return int(sock.getsockname()[1])


def test_a_udp_flood_never_silences_the_warner_and_its_kernel_drops_are_said() -> None:
    hub = BusSettings.hub(f"udpflood-{free_port()}", free_port())
    rig = Node(NodeSettings(name="rig", bus=hub))
    warnings: list[tuple[float, dict[str, Any]]] = []
    rig.subscribe(
        keys.WARNER_WARNING, lambda p, _m: warnings.append((time.monotonic(), json.loads(p)))
    )
    port = _free_udp_port()
    settings = WarnerAppSettings.model_validate(
        {
            "node": {"name": "rlrws-warner", "bus": hub.connecting().model_dump()},
            "v2x_udp": {"listen": f"127.0.0.1:{port}"},
        }
    )
    node, ports = build(settings)
    threads = [threading.Thread(target=n.run, daemon=True) for n in (rig, node)]
    for thread in threads:
        thread.start()
    spat = encode_frame(rig_spat(datetime.now(UTC))).hex()
    try:
        deadline = time.monotonic() + WAIT_S
        while len(warnings) < 2 and time.monotonic() < deadline:  # the warner is up
            time.sleep(0.1)
        assert len(warnings) >= 2, "no warning before the flood"
        flood_start = time.monotonic()
        flooder = subprocess.run(
            [sys.executable, "-c", FLOODER, *map(str, (port, DATAGRAMS, BURST, FLOOD_S)), spat],
            capture_output=True,
            text=True,
            timeout=WAIT_S,
            check=True,
        )
        flood_end = time.monotonic()
        sent = int(flooder.stdout)
        time.sleep(1.0)  # the buffer is read empty; then one datagram brings the final count
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sender:
            sender.sendto(b"after the flood", ("127.0.0.1", port))
        sent += 1
        deadline = time.monotonic() + WAIT_S
        while time.monotonic() < deadline:
            last = warnings[-1][1]["counters"]
            read = last.get("v2x_udp.received", 0) + last.get("v2x_udp.kernel_dropped", 0)
            if read >= sent and warnings[-1][0] > flood_end + 1.0:
                break
            time.sleep(0.2)
    finally:
        node.stop()
        rig.stop()
        for thread in threads:
            thread.join(5.0)
        ports.close()

    times = [t for t, _ in warnings if flood_start - MAX_GAP_S <= t <= flood_end + MAX_GAP_S]
    gaps = [b - a for a, b in zip(times, times[1:], strict=False)]
    in_flood = [t for t in times if flood_start <= t <= flood_end]
    report = f"{len(in_flood)} warnings in {flood_end - flood_start:.1f} s, gaps {gaps}"
    assert len(in_flood) >= MIN_WARNINGS_IN_FLOOD and max(gaps) <= MAX_GAP_S, report

    counters = warnings[-1][1]["counters"]
    dropped, received = counters["v2x_udp.kernel_dropped"], counters["v2x_udp.received"]
    print(f"{report}; {sent} sent, {received} read, {dropped} dropped by the kernel")
    assert dropped > 0
    # every datagram read or counted (a drop before the socket, in the loopback device's
    # backlog, is not the socket's to count: allowed up to 1 %)
    assert 0.99 * sent <= received + dropped <= sent, (sent, received, dropped)

    said = 0
    for (_, before), (_, warning) in zip(warnings, warnings[1:], strict=False):
        grew = warning["counters"].get("v2x_udp.kernel_dropped", 0) - before["counters"].get(
            "v2x_udp.kernel_dropped", 0
        )
        if grew > 0:
            assert warning["status"] == "degraded", warning
            assert f"lost on v2x_udp 127.0.0.1:{port} (kernel" in warning["reason"], warning
            said += 1
    assert said >= 1 and counters["overload"] >= said
