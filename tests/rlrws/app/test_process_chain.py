"""The three processes as a user starts them, on the wall clock: rsu-sim, obu-sim, rlrws-warner.

A stand-in rig (a hub node in this test) publishes signal and vehicle truth at 10 Hz.
The tests run in file order on one chain: the warner warns from what the simulators emit;
garbage on every warner input key is counted and changes nothing; a SPaT that stops
arriving turns the warner `degraded`; every process stops cleanly on SIGTERM.
Waiting is bounded by deadlines; nothing passes or fails on a timing.
"""

from __future__ import annotations

import signal
import subprocess
import threading
import time
from collections.abc import Callable, Iterator
from datetime import UTC, datetime

import pytest
import zenoh
from support.chain_world import PROCESSES, Chain, signal_truth, start_chain, vehicles_truth

from rlrws.bus import BusSettings, NodeSettings, dbc, keys, open_session
from rlrws.bus.can_zenoh import encode_can_frame
from rlrws.bus.config import free_port
from rlrws.j2735 import encode_frame
from rlrws.j2735.examples import rig_spat
from rlrws.messages.can_frames import RadarLead

pytestmark = pytest.mark.processes

T0 = datetime(2026, 12, 31, 23, 59, 57, tzinfo=UTC)  # hour and year roll over at t = 3 s
WAIT_S = 60.0  # generous: three interpreters start on two cores
ADVICE = ("ok", "fallback")


class Realtime:
    """The chain plus the rig's truth loop, which the stale-SPaT test can silence."""

    def __init__(self, chain: Chain) -> None:
        self.chain = chain
        self.send_signal_truth = True
        self.stop = threading.Event()
        pub_signal = chain.node.publisher(keys.TRUTH_SIGNAL)
        pub_vehicles = chain.node.publisher(keys.TRUTH_VEHICLES)

        def loop() -> None:
            while not self.stop.wait(0.1):
                t_s = chain.node.clock.now_s()
                if self.send_signal_truth:
                    pub_signal.put(signal_truth(t_s), created_s=t_s)
                pub_vehicles.put(vehicles_truth(t_s), created_s=t_s)

        self.threads = [
            threading.Thread(target=chain.node.run, daemon=True),
            threading.Thread(target=loop, daemon=True),
        ]
        for thread in self.threads:
            thread.start()

    def wait_for(self, what: str, cond: Callable[[Chain], bool]) -> None:
        deadline = time.monotonic() + WAIT_S
        while time.monotonic() < deadline:
            with self.chain.lock:
                if cond(self.chain):
                    return
            if (dead := self.chain.dead()) is not None:
                pytest.fail(dead)
            time.sleep(0.05)
        pytest.fail(f"timed out waiting for {what}; warner log:\n{self.chain.log('rlrws-warner')}")

    def close(self) -> None:
        self.stop.set()
        self.chain.kill()
        self.chain.node.stop()
        for thread in self.threads:
            thread.join(5.0)


@pytest.fixture(scope="module")
def rig(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Realtime]:
    epoch = time.time()
    hub = BusSettings.hub(f"chain-rt-{free_port()}", free_port())
    settings = NodeSettings(name="rig", bus=hub, utc_epoch=T0, epoch_unix_s=epoch)
    r = Realtime(start_chain(tmp_path_factory.mktemp("chain-rt"), settings, T0, epoch))
    try:
        yield r
    finally:
        r.close()


def test_the_warner_warns_from_what_the_simulators_emit(rig: Realtime) -> None:
    rig.wait_for(
        "a warning with advice", lambda c: bool(c.warnings) and c.warnings[-1]["status"] in ADVICE
    )
    w = rig.chain.last_warning()
    assert w["algorithm"] == "rlrws"
    assert w["diagnostics"]["lane_id"] == 1 and w["diagnostics"]["signal_group"] == 2
    assert w["diagnostics"]["phase_now"] == "R"
    assert -310.0 < w["diagnostics"]["ego_x_m"] < -20.0
    assert all(w["inputs"][k] is not None for k in ("spat", "map", "gnss", "can", "radar"))
    assert w["counters"]["v2x.decoded"] > 0 and w["counters"]["can.decoded"] > 0
    rig.wait_for("every node's heartbeat", lambda c: set(PROCESSES) <= set(c.status))


def test_garbage_on_every_input_key_is_counted_and_the_warner_keeps_running(
    rig: Realtime,
) -> None:
    chain = rig.chain
    before = chain.last_warning()["counters"]
    replaced_before = chain.status["rlrws-warner"]["counters"].get("replaced.obu/gnss", 0)
    input_keys = (keys.OBU_V2X, keys.OBU_GNSS, keys.can("vehicle"))
    pubs = [chain.node.publisher(k) for k in input_keys]
    radar = encode_can_frame(dbc.encode(RadarLead(10.0, 0.0, True)))
    spat = encode_frame(rig_spat(T0))
    garbage = [b"", b"\x00", b"\xff" * 9, b"\x30\x14" * 200, radar[:-4], spat[: len(spat) // 2]]
    raw: zenoh.Session = open_session(chain.hub.connecting())
    try:
        for payload in garbage:
            for key, pub in zip(input_keys, pubs, strict=True):
                pub.put(payload)
                raw.put(f"{chain.hub.prefix}/{key}", payload)  # and without an envelope
    finally:
        raw.close()

    def counted(c: Chain) -> bool:
        """Every garbage payload rejected; on GNSS, or replaced by a newer one before the
        warner got to it (only the latest fix waits)."""
        now = c.warnings[-1]["counters"]
        replaced = c.status["rlrws-warner"]["counters"].get("replaced.obu/gnss", 0)
        gnss = now.get("gnss.rejected", 0) + replaced - replaced_before
        return gnss >= before.get("gnss.rejected", 0) + len(garbage) and all(
            now.get(f"{k}.rejected", 0) >= before.get(f"{k}.rejected", 0) + len(garbage)
            for k in ("v2x", "can")
        )

    rig.wait_for("the garbage to be counted", counted)
    n = len(chain.warnings)
    rig.wait_for("two more warnings", lambda c: len(c.warnings) >= n + 2)
    assert chain.last_warning()["status"] in ADVICE
    rig.wait_for(
        "the dropped envelope-less samples in the warner's heartbeat",
        lambda c: c.status["rlrws-warner"]["counters"]["malformed"] >= len(garbage) * 3,
    )


def test_a_stale_spat_turns_the_warner_degraded(rig: Realtime) -> None:
    rig.send_signal_truth = False  # the controller goes quiet: the RSU withholds SPaT
    rig.wait_for("a degraded warning", lambda c: c.warnings[-1]["status"] == "degraded")
    w = rig.chain.last_warning()
    # degraded once the SPaT is older than its 0.5 s limit (at the next prediction's alarm):
    # since its arrival, or, first, by its own stamp where the last SPaT came later than the
    # intersection's usual lag (`rlrws.app.consistency.stale_stamp`)
    assert "spat" in w["reason"]
    assert w["inputs"]["spat"] > 0.5 or "beyond this intersection's usual" in w["reason"]
    assert w["color"] == "none"  # never a stale green
    rig.wait_for(
        "the warner's degraded heartbeat",
        lambda c: c.status["rlrws-warner"]["state"] == "degraded",
    )
    rig.send_signal_truth = True
    rig.wait_for("recovery", lambda c: c.warnings[-1]["status"] in ADVICE)


@pytest.mark.parametrize("name", list(PROCESSES))
def test_each_process_stops_cleanly_on_sigterm(rig: Realtime, name: str) -> None:
    proc = rig.chain.procs[name]
    proc.send_signal(signal.SIGTERM)
    try:
        code = proc.wait(timeout=WAIT_S)
    except subprocess.TimeoutExpired:
        pytest.fail(f"{name} ignored SIGTERM:\n{rig.chain.log(name)}")
    assert code == 0, rig.chain.log(name)
    assert "Traceback" not in rig.chain.log(name)
    rig.wait_for(f"{name} saying stopping", lambda c: c.status[name]["state"] == "stopping")
