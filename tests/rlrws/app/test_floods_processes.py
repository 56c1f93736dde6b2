"""The issue's two floods on real processes: a hub with the run's access control and the warner,
started as a rig starts them, in realtime.

The flooder is a legitimate participant: this test's `obu-sim` node, with obu-sim's
credentials (an unauthenticated one is refused at the hub). It sends what an OBU sends (SPaT
and ego fix at 10 Hz, MAP at 1 Hz, each SPaT stamped with the time it is made), then on top,
rate-limited to 10k/s, (a) the current SPaT over and over on `obu/v2x`, (b) BSMs of vehicles
with a new id each, all on the ego's lane. The rig's node (rig credentials) hears every
warning and heartbeat.

What is asserted is what the design guarantees whatever the machine's speed: every message
is handled or counted as dropped; every drop beyond the quiet allowance is said in a
`degraded` warning (`overload: ...`); every decision (a warning with advice) is on inputs
younger than their 0.5 s limits; no warning cycle goes missing; at most 64 connected
vehicles are used; the warner's memory stays bounded. How many messages the warner drops
depends on the machine, and is only reported.
"""

from __future__ import annotations

import json
import re
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pytest
from support.warner_inputs import T0, bsm_frame, map_frame, spat_frame

from hil.run.participants import PARTICIPANTS, access_policy
from rlrws.app.freshness import StalenessSettings
from rlrws.app.inputs import InputSettings
from rlrws.bus import BusSettings, Envelope, Node, NodeSettings, keys
from rlrws.bus.access import HUB, write_run_credentials
from rlrws.bus.config import free_port

pytestmark = [pytest.mark.processes, pytest.mark.timeout(240)]

WAIT_S = 60.0  # generous: interpreters start on two shared cores
RATE_HZ = 10_000.0  # the flood rate, as an upper bound (the flooder never exceeds it)
FLOOD_S = 4.0  # 40k messages at most
WARN_PERIOD_S = 1.0  # the warner's default warn_period_s
IN_TRANSIT = 5  # messages of the 20/s quiet stream on their way when a heartbeat is sent
QUIET_CYCLES = 3  # warning cycles of normal input before and after each flood
DRAIN_CYCLES = 20
"""More cycles after a flood, until a warning with advice again: what is still in flight when
the flooder stops (a bounded backlog, the flooder's own queue on a loaded machine) is worked
off at the warner's pace, which the test does not assume."""
EGO_START_M, EGO_SPEED_MPS = 300.0, 5.0  # south of the reference, northbound to the bar
PHANTOM_M = 150.0  # where the flood's vehicles claim to be: on the lane, ahead of the ego
ADVICE = ("ok", "fallback")
LIMITS = StalenessSettings()
INPUTS = InputSettings()
RSS_BOUND_KB = 64 * 1024
"""How much the warner's resident memory may grow under a flood. What it holds of a flood is
bounded by design: 128 waiting V2X frames (a few hundred bytes each with their envelope) and at
most 2 x 64 tracked vehicles, well under 1 MB. 64 MB leaves room for the interpreter's arenas
and Zenoh's receive buffers, and is a quarter of what 40k vehicles kept for good would take
at the issue's measured growth (617 MB for 98.8k ids: about 6.2 KB each, 250 MB)."""


def rss_kb(pid: int) -> int:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1])
    raise AssertionError(f"no VmRSS for {pid}")


def cycle_of(counters: dict[str, int]) -> int:
    """The warner's cycle number: every cycle counts one `warning.<status>`."""
    return sum(n for k, n in counters.items() if k.startswith("warning."))


def new_id_frames() -> Callable[[int], bytes]:
    """BSMs on the ego's lane with the id `k`: one encoding, the 32 id bits set per frame
    (encoding each of 40k frames would take longer than the flood)."""
    zeros = bsm_frame(PHANTOM_M, EGO_SPEED_MPS, temp_id=b"\x00" * 4)
    ones = bsm_frame(PHANTOM_M, EGO_SPEED_MPS, temp_id=b"\xff" * 4)
    n_bits = 8 * len(zeros)
    base, mask = (
        int.from_bytes(zeros, "big"),
        int.from_bytes(ones, "big") ^ int.from_bytes(zeros, "big"),
    )
    assert bin(mask).count("1") == 32, "the id is not one plain 32-bit field"
    shift = (mask & -mask).bit_length() - 1
    assert mask >> shift == 0xFFFFFFFF

    def frame(k: int) -> bytes:
        return (base | ((k + 1) << shift)).to_bytes(n_bits // 8, "big")

    return frame


@dataclass
class Heard:
    """What the rig heard: every warning and every heartbeat of the warner, in order."""

    warnings: list[dict[str, Any]] = field(default_factory=list)
    beats: list[dict[str, Any]] = field(default_factory=list)
    lock: threading.Lock = field(default_factory=threading.Lock)


class Obu:
    """obu-sim's stream (10 Hz SPaT and fix, 1 Hz MAP), and a flood on top when asked."""

    def __init__(self, node: Node) -> None:
        self.node = node
        self.v2x, self.gnss = node.publisher(keys.OBU_V2X), node.publisher(keys.OBU_GNSS)
        self.sent = {"v2x": 0, "gnss": 0}
        self.flood: Callable[[int], bytes] | None = None
        self.flooded = 0
        self.stop = threading.Event()
        self.spat = b""
        self.thread = threading.Thread(target=self._loop, daemon=True)

    def _put(self, kind: str, payload: bytes) -> None:
        (self.v2x if kind == "v2x" else self.gnss).put(payload)
        self.sent[kind] += 1

    def _loop(self) -> None:
        clock, tick, flood_t0, flood_sent = self.node.clock, 0, 0.0, 0
        next_s = clock.now_s()
        while not self.stop.is_set():
            now_s = clock.now_s()
            if now_s >= next_s:
                if tick % 10 == 0:
                    self._put("v2x", map_frame())
                self.spat = spat_frame(now_s, red_end_s=300.0)  # stamped now
                self._put("v2x", self.spat)
                south_m = EGO_START_M - EGO_SPEED_MPS * now_s
                self._put("gnss", bsm_frame(south_m, EGO_SPEED_MPS))
                tick, next_s = tick + 1, next_s + 0.1
            flood = self.flood
            if flood is None:
                flood_t0, flood_sent = now_s, 0
            else:  # never above RATE_HZ; at most 200 at once, so the stream goes on
                due = min(int((now_s - flood_t0) * RATE_HZ) - flood_sent, 200)
                for _ in range(max(due, 0)):
                    self._put("v2x", flood(self.flooded))
                    self.flooded += 1
                    flood_sent += 1
            time.sleep(0.001)


@dataclass
class Run:
    hub: subprocess.Popen[bytes]
    warner: subprocess.Popen[bytes]
    logs: dict[str, Path]
    rig: Node
    obu: Obu
    heard: Heard

    def log(self, name: str) -> str:
        return self.logs[name].read_text(errors="replace")[-3000:]

    def wait_for(self, what: str, cond: Callable[[Heard], bool]) -> None:
        deadline = time.monotonic() + WAIT_S
        while time.monotonic() < deadline:
            with self.heard.lock:
                if cond(self.heard):
                    return
            for name, proc in (("hub", self.hub), ("rlrws-warner", self.warner)):
                if proc.poll() is not None:
                    pytest.fail(f"{name} exited ({proc.returncode}):\n{self.log(name)}")
            time.sleep(0.05)
        pytest.fail(f"timed out waiting for {what}; warner log:\n{self.log('rlrws-warner')}")

    def cycles(self, n: int) -> None:
        """Wait for `n` more warning cycles."""
        with self.heard.lock:
            have = len(self.heard.warnings)
        self.wait_for(f"{n} warning cycles", lambda h: len(h.warnings) >= have + n)

    def beat_after(self, cycle: int) -> dict[str, Any]:
        """The first heartbeat published after the warning of `cycle` (its drop counts)."""
        self.wait_for(
            f"a heartbeat after cycle {cycle}",
            lambda h: any(cycle_of(b["counters"]) >= cycle for b in h.beats),
        )
        with self.heard.lock:
            return next(b for b in self.heard.beats if cycle_of(b["counters"]) >= cycle)


def _start(argv: list[str], log: Path) -> subprocess.Popen[bytes]:
    with log.open("wb") as out:
        return subprocess.Popen([sys.executable, "-m", *argv], stdout=out, stderr=subprocess.STDOUT)


@pytest.fixture(scope="module")
def run(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Run]:
    tmp = tmp_path_factory.mktemp("floods")
    port = free_port()
    hub = BusSettings.hub(f"floods-{port}", port)
    creds = write_run_credentials(access_policy(PARTICIPANTS, hub.run_id), tmp / "creds")
    logs = {name: tmp / f"{name}.log" for name in ("hub", "rlrws-warner")}
    hub_proc = _start(
        ["rlrws.bus.hub", "--run-id", hub.run_id, "--port", str(port)]
        + ["--access", str(creds[HUB])],
        logs["hub"],
    )
    epoch = time.time()

    def node(name: str) -> NodeSettings:
        bus = hub.connecting(credentials_file=creds[name])
        return NodeSettings(name=name, bus=bus, utc_epoch=T0, epoch_unix_s=epoch)

    config = tmp / "rlrws-warner.json"
    config.write_text(json.dumps({"node": node("rlrws-warner").model_dump(mode="json")}))
    warner = _start(["rlrws.app.main", "--config", str(config)], logs["rlrws-warner"])
    rig, obu_node, heard = None, None, Heard()
    try:
        rig, obu_node = Node(node("rig")), Node(node("obu-sim"))

        def on_warning(payload: bytes, _meta: Envelope) -> None:
            with heard.lock:
                heard.warnings.append(json.loads(payload))

        def on_status(payload: bytes, _meta: Envelope) -> None:
            body = json.loads(payload)
            if body["name"] == "rlrws-warner":
                with heard.lock:
                    heard.beats.append(body)

        rig.subscribe(keys.WARNER_WARNING, on_warning)
        rig.subscribe(keys.NODE_STATUS_ALL, on_status)
        obu = Obu(obu_node)
        threads = [threading.Thread(target=n.run, daemon=True) for n in (rig, obu_node)]
        for thread in threads:
            thread.start()
        obu.thread.start()
        r = Run(hub_proc, warner, logs, rig, obu, heard)
        r.wait_for(
            "a warning with advice", lambda h: any(w["status"] in ADVICE for w in h.warnings)
        )
        yield r
        obu.stop.set()
        obu.thread.join(5.0)
        warner.send_signal(signal.SIGTERM)
        assert warner.wait(WAIT_S) == 0, r.log("rlrws-warner")
    finally:
        for n in (obu_node, rig):
            if n is not None:
                n.stop()
        for proc in (warner, hub_proc):
            if proc.poll() is None:
                proc.kill()
                proc.wait()


@dataclass
class Window:
    """The warnings of a flood's cycles (from quiet before to quiet after), and how the
    warner's heartbeat counters (drops, handled, timer overruns) grew over them."""

    warnings: list[dict[str, Any]]
    grew: dict[str, int]
    max_rss_kb: int
    flooded: int


def flood(run: Run, frames: Callable[[int], bytes]) -> tuple[Window, int]:
    """Quiet cycles, the flood (FLOOD_S at most RATE_HZ), quiet cycles again: the window of
    cycles from before the flood to after it, and the warner's RSS before it."""
    run.cycles(QUIET_CYCLES)
    with run.heard.lock:
        first = run.heard.warnings[-1]
    before = run.beat_after(cycle_of(first["counters"]))
    sent_before = dict(run.obu.sent)  # right after the heartbeat: quiet, a few in transit
    rss_before = rss_kb(run.warner.pid)
    max_rss, flooded_before = rss_before, run.obu.flooded
    run.obu.flood = frames
    end = time.monotonic() + FLOOD_S
    while time.monotonic() < end:
        max_rss = max(max_rss, rss_kb(run.warner.pid))
        time.sleep(0.05)
    run.obu.flood = None
    for _ in range(QUIET_CYCLES + 1):  # the backlog drains, the phantoms expire
        run.cycles(1)
        max_rss = max(max_rss, rss_kb(run.warner.pid))
    for _ in range(DRAIN_CYCLES):  # a loaded machine takes longer to work off the flood
        with run.heard.lock:
            if run.heard.warnings[-1]["status"] in ADVICE:
                break
        run.cycles(1)
        max_rss = max(max_rss, rss_kb(run.warner.pid))
    with run.heard.lock:
        last = run.heard.warnings[-1]
        warnings = [
            w
            for w in run.heard.warnings
            if cycle_of(first["counters"]) < cycle_of(w["counters"]) <= cycle_of(last["counters"])
        ]
    after = run.beat_after(cycle_of(last["counters"]))
    sent = {k: n - sent_before[k] for k, n in run.obu.sent.items()}
    drops = {
        k: n - before["counters"].get(k, 0)
        for k, n in after["counters"].items()
        if isinstance(n, int)
    }
    # every message sent in the window was handled or counted as dropped, none silently
    # (IN_TRANSIT: what was on its way at the two heartbeats, in the quiet cycles around)
    for kind, key in (("v2x", keys.OBU_V2X), ("gnss", keys.OBU_GNSS)):
        dropped = drops.get(f"replaced.{key}", 0) + drops.get(f"lost.{key}", 0)
        counted = drops.get(f"{kind}.received", 0) + dropped
        assert abs(counted - sent[kind]) <= IN_TRANSIT, (kind, sent, drops)
    window = Window(warnings, drops, max_rss, run.obu.flooded - flooded_before)
    return window, rss_before


_LOST = re.compile(r"(\d+) lost on obu/v2x")
_REPLACED = re.compile(r"(\d+) replaced by newer on obu/v2x")


def check_said_and_fresh(window: Window, rss_before_kb: int) -> None:
    """What both floods must leave, whatever the machine's speed."""
    ws = window.warnings
    cycles = [cycle_of(w["counters"]) for w in ws]
    # no cycle missing: the rig heard every one, and the timer skipped none unreported
    assert cycles == list(range(cycles[0], cycles[0] + len(ws)))
    # the timer keeps its 1 s grid: a gap of a whole period more only after an overrun, which
    # the heartbeat counts
    gaps = [b["t_s"] - a["t_s"] for a, b in zip(ws, ws[1:], strict=False)]
    skipped = sum(1 for g in gaps if g >= 2 * WARN_PERIOD_S)
    assert skipped <= window.grew.get("timer_overruns", 0), gaps
    # every drop said, at least once: all that was lost, and replacements beyond the
    # per-cycle allowance (an alarm between two warnings says early what the cycle's own
    # warning says again, and the windows' heartbeats need not fall on cycle boundaries, so
    # a drop may be said twice, never not at all)
    stated_lost = sum(int(n) for w in ws for n in _LOST.findall(w["reason"]))
    assert stated_lost >= window.grew.get(f"lost.{keys.OBU_V2X}", 0)
    stated_replaced = sum(int(n) for w in ws for n in _REPLACED.findall(w["reason"]))
    unstated = sum(1 for w in ws if not _REPLACED.search(w["reason"]))
    replaced = window.grew.get(f"replaced.{keys.OBU_V2X}", 0)
    assert stated_replaced + INPUTS.max_replaced_per_cycle * unstated >= replaced
    for w in ws:
        if _LOST.search(w["reason"]) or _REPLACED.search(w["reason"]):
            assert w["status"] == "degraded" and w["color"] == "none", w
        ages = w["inputs"]
        assert ages["spat"] is not None and ages["gnss"] is not None, w
        assert ages["spat"] >= 0.0 and ages["gnss"] >= 0.0, w  # never younger than arrival
        if w["status"] in ADVICE:  # a decision: on inputs within their limits, by age since
            assert ages["spat"] < LIMITS.spat_max_age_s, w  # arrival
            assert ages["gnss"] < LIMITS.gnss_max_age_s, w
            # and the SPaT's own stamp (made when sent) is that young too, give or take the
            # stamp-to-arrival tolerance: never the backlog's seconds-old SPaT
            age_s = w["t_s"] - w["spat_stamp_s"]
            assert age_s < LIMITS.spat_max_age_s + LIMITS.spat_clock_tolerance_s, w
        assert w["diagnostics"]["connected_on_lane"] <= INPUTS.max_connected, w
    # once the flood has stopped the warner decides again
    assert ws[-1]["status"] in ADVICE, (ws[-1]["reason"], ws[-1]["inputs"])
    assert window.max_rss_kb - rss_before_kb < RSS_BOUND_KB, (rss_before_kb, window.max_rss_kb)


def test_a_spat_flood_leaves_decisions_on_fresh_inputs_and_says_overload(run: Run) -> None:
    window, rss_before = flood(run, lambda _k: run.obu.spat)
    print(
        f"SPaT flood: {window.flooded} sent, drops {window.grew.get('replaced.obu/v2x', 0)} "
        f"replaced / {window.grew.get('lost.obu/v2x', 0)} lost, "
        f"statuses {[w['status'] for w in window.warnings]}, "
        f"RSS {rss_before} -> max {window.max_rss_kb} kB"
    )
    check_said_and_fresh(window, rss_before)
    # SPaTs are latest wins: a SPaT flood pushes nothing else out of the backlog
    assert window.grew.get(f"lost.{keys.OBU_V2X}", 0) == 0


def test_a_flood_of_new_connected_vehicles_is_capped_said_and_forgotten(run: Run) -> None:
    window, rss_before = flood(run, new_id_frames())
    evicted = [w["counters"].get("connected.evicted", 0) for w in window.warnings]
    print(
        f"BSM flood: {window.flooded} sent, drops {window.grew.get('lost.obu/v2x', 0)} lost, "
        f"evicted {evicted[-1] - evicted[0]}, statuses {[w['status'] for w in window.warnings]}, "
        f"on lane {[w['diagnostics']['connected_on_lane'] for w in window.warnings]}, "
        f"RSS {rss_before} -> max {window.max_rss_kb} kB"
    )
    check_said_and_fresh(window, rss_before)
    # a cycle in which vehicles beyond the cap were forgotten says so
    for prev, w in zip(window.warnings, window.warnings[1:], strict=False):
        if w["counters"].get("connected.evicted", 0) > prev["counters"].get("connected.evicted", 0):
            assert w["status"] == "degraded", w
            assert w["reason"].startswith("stale") or (
                f"connected vehicles beyond the {INPUTS.max_connected}" in w["reason"]
            ), w
    # the phantoms expire once the flood stops
    assert window.warnings[-1]["diagnostics"]["connected_on_lane"] == 0
