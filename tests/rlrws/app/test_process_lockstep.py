"""The three processes in lockstep under a stand-in rig: exact, reproducible timing.

The rig grants simulated time in 0.1 s steps, publishing truth at each step, the way
`hil.run.rig` does. In lockstep the warner's cycle is exact: one warning per second of simulated
time, and the SPaT it used is as old as the RSU's 0.15 s air latency plus its 10 Hz phase.
"""

from __future__ import annotations

from collections.abc import Iterator
from datetime import UTC, datetime

import pytest
from support.chain_world import Chain, lockstep_run, start_chain

from rlrws.bus import BusSettings, NodeSettings
from rlrws.bus.config import free_port

T0 = datetime(2026, 12, 31, 23, 59, 58, tzinfo=UTC)  # hour and year roll over at t = 2 s
STEP_S = 0.1
RUN_S = 6.0


@pytest.fixture(scope="module")
def run(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Chain]:
    hub = BusSettings.hub(f"chain-ls-{free_port()}", free_port())
    settings = NodeSettings(name="rig", bus=hub, time_mode="lockstep", utc_epoch=T0)
    chain = start_chain(tmp_path_factory.mktemp("chain-ls"), settings, T0)
    with lockstep_run(chain, RUN_S, STEP_S) as done:
        yield done


def test_one_warning_per_simulated_second(run: Chain) -> None:
    assert [w["t_s"] for w in run.warnings] == [float(t) for t in range(int(RUN_S) + 1)]


def test_the_warner_gets_its_inputs_with_their_exact_latencies(run: Chain) -> None:
    advised = [w for w in run.warnings if w["status"] in ("ok", "fallback")]
    assert advised, [w["reason"] for w in run.warnings]
    w = advised[-1]
    # SPaT created at the RSU's 10 Hz ticks, delivered 0.15 s later: 0.05 s old at a full
    # second (the tick at T - 0.2 s arrives at T - 0.05 s; the one at T - 0.1 s is in flight).
    assert w["inputs"]["spat"] == pytest.approx(0.05, abs=1e-6)
    assert w["diagnostics"]["phase_now"] == "R"
    assert w["diagnostics"]["ego_x_m"] == pytest.approx(-300.0 + 5.0 * (w["t_s"] - 0.1), abs=1.0)


def test_the_first_warning_is_degraded_not_green(run: Chain) -> None:
    first = run.warnings[0]
    assert first["t_s"] == 0.0 and first["status"] == "degraded" and first["color"] == "none"
