"""The warner's background core: same warnings as a core built up front, whenever it is ready;
a failed warm-up only logged; a core that cannot be built fails loudly."""

from __future__ import annotations

import dataclasses
import logging
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from rlrws.app import warmup
from rlrws.app.warmup import BackgroundCore, CoreLoadError, build_warner
from rlrws.baseline.settings import BaselineWarnerSettings
from rlrws.baseline.warner import BaselineWarner
from rlrws.common.types import Phase, PhaseEvent, SignalTiming, VehicleState, WarningOutput
from rlrws.core.settings import WarnerSettings
from rlrws.messages.heartbeat import Heartbeat
from rlrws.proposed import warner as proposed
from rlrws.proposed.settings import ProposedSettings
from rlrws.proposed.warner import ProposedWarner

RED = SignalTiming(0.0, (PhaseEvent(Phase.RED, likely_end_s=40.0), PhaseEvent(Phase.GREEN)))


def approach(core: ProposedWarner | BackgroundCore, warn: bool = True) -> list[WarningOutput]:
    """A lone car 250 m before a red at 24.6 m/s, observed at 10 Hz, 8 s of it."""
    out = []
    core.observe_signal(RED)
    for k in range(81):
        t = k / 10
        core.observe_ego(VehicleState(t, -250.0 + 24.6 * t, 24.6))
        core.observe_lead(None)
        core.observe_connected(())
        if k % 2 == 0:
            core.predict(t)
        if warn and k % 10 == 0:  # compute time aside, every field must be equal
            out.append(dataclasses.replace(core.warn(t), solve_ms=0.0))
    return out


def test_warnings_are_those_of_a_core_built_up_front() -> None:
    core = BackgroundCore(ProposedSettings())
    core.prepare()
    core.prepare()  # idempotent
    got = approach(core)
    assert core.warmup_error is None
    assert got == approach(ProposedWarner())
    assert core.diagnostics == core.warner.diagnostics


def test_a_core_never_started_is_built_at_its_first_warning() -> None:
    core = BackgroundCore(ProposedSettings())
    assert approach(core) == approach(ProposedWarner())


def test_calls_made_while_it_loads_are_replayed_in_order() -> None:
    release = threading.Event()

    def slow_build(settings: ProposedSettings) -> ProposedWarner:
        release.wait(10.0)
        return build_warner(settings)

    core = BackgroundCore(ProposedSettings(), build=slow_build)
    core.prepare()
    approach(core, warn=False)  # 8 s of observations and 41 predictions, all queued
    assert not core.ready
    assert core.predict(8.0) is None
    release.set()
    got = dataclasses.replace(core.warn(8.0), solve_ms=0.0)

    bare = ProposedWarner()
    approach(bare, warn=False)
    bare.predict(8.0)
    assert got == dataclasses.replace(bare.warn(8.0), solve_ms=0.0)
    assert core.diagnostics.reason == bare.diagnostics.reason


def test_a_failing_warm_up_is_logged_and_changes_nothing(
    monkeypatch: pytest.MonkeyPatch, caplog: pytest.LogCaptureFixture
) -> None:
    def broken(_mpc: object) -> None:
        raise RuntimeError("no cache here")

    monkeypatch.setattr(proposed.MpcWarner, "prepare", broken)
    core = BackgroundCore(ProposedSettings())
    with caplog.at_level(logging.WARNING, logger="rlrws.app"):
        got = approach(core)
    assert core.warmup_error == "RuntimeError: no cache here"
    assert "warm-up failed" in caplog.text
    assert got == approach(ProposedWarner())


def test_a_core_that_cannot_be_built_fails_its_warning_and_tells_once() -> None:
    told: list[CoreLoadError] = []

    def broken(_settings: ProposedSettings) -> ProposedWarner:
        raise ImportError("No module named 'filterpy'")

    core = BackgroundCore(ProposedSettings(), build=broken, on_failure=told.append)
    core.prepare()
    with pytest.raises(CoreLoadError, match="could not be built: ImportError: No module named"):
        core.warn(0.0)
    with pytest.raises(CoreLoadError):
        core.observe_ego(VehicleState(0.1, -98.0, 20.0))
    assert len(told) == 1
    assert isinstance(told[0].__cause__, ImportError)


@pytest.mark.processes
def test_the_process_starts_without_the_filter_stack() -> None:
    """The point of the background core: none of it is imported with the process's code."""
    code = (
        "import sys, rlrws.app.main; "
        "stack = ('filterpy', 'scipy.stats', 'rlrws.prediction.compiled'); "
        "print(sorted(m for m in stack if m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


def test_the_registered_warner_is_built() -> None:
    assert isinstance(build_warner(BaselineWarnerSettings()), BaselineWarner)
    assert isinstance(build_warner(ProposedSettings()), ProposedWarner)
    with pytest.raises(ValueError, match="not warner 'rlrws'"):  # only its own model's
        build_warner(WarnerSettings())


def test_the_warner_process_stops_with_an_error_when_its_core_cannot_be_built(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, caplog: pytest.LogCaptureFixture
) -> None:
    from rlrws.app import main as warner_main
    from rlrws.bus.config import BusSettings, free_port
    from rlrws.bus.node import Node, NodeSettings

    def broken(_settings: ProposedSettings) -> ProposedWarner:
        raise ImportError("No module named 'filterpy'")

    monkeypatch.setattr(warmup, "build_warner", broken)
    hub = BusSettings.hub(f"core-fail-{free_port()}", free_port())
    endpoint = hub.endpoints[0]
    config = tmp_path / "warner.toml"
    config.write_text(
        f'[node]\nname = "rlrws-warner"\n[node.bus]\nrun_id = "{hub.run_id}"\n'
        f'endpoints = ["{endpoint}"]\n'
    )
    hub_node = Node(NodeSettings(name="hub", bus=hub))
    try:
        with caplog.at_level(logging.ERROR, logger="rlrws.app"):
            code = warner_main.main(["--config", str(config)])
    finally:
        hub_node.close()
    assert code == warner_main.EXIT_CORE_FAILED
    assert "warner core could not be built: ImportError" in caplog.text


def test_ready_is_told_once_when_the_core_is_built_and_never_for_a_broken_one() -> None:
    release = threading.Event()

    def slow_build(settings: ProposedSettings) -> ProposedWarner:
        release.wait(10.0)
        return build_warner(settings)

    told: list[str] = []
    core = BackgroundCore(ProposedSettings(), build=slow_build, on_ready=lambda: told.append("ok"))
    core.prepare()
    approach(core, warn=False)
    assert told == []
    release.set()
    core.warn(8.0)
    assert told == ["ok"]

    def broken(_settings: ProposedSettings) -> ProposedWarner:
        raise ImportError("No module named 'casadi'")

    failed = BackgroundCore(ProposedSettings(), build=broken, on_ready=lambda: told.append("bad"))
    failed.prepare()
    with pytest.raises(CoreLoadError):
        failed.warn(0.0)
    assert told == ["ok"]


@pytest.mark.processes
def test_the_warner_process_says_ready_only_once_its_core_is_built(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Its heartbeat: `"ready": false` while the core loads (a rig gives it a CPU core of its
    own meanwhile, `hil.run.cpus`), true after."""
    from rlrws.app import main as warner_main
    from rlrws.bus.config import BusSettings, free_port
    from rlrws.bus.node import Node, NodeSettings

    release = threading.Event()

    def slow_build(settings: ProposedSettings) -> ProposedWarner:
        release.wait(20.0)
        return build_warner(settings)

    monkeypatch.setattr(warmup, "build_warner", slow_build)
    hub = BusSettings.hub(f"core-ready-{free_port()}", free_port())
    hub_node = Node(NodeSettings(name="hub", bus=hub, time_mode="realtime", epoch_unix_s=0.0))
    seen: list[bool] = []
    got_one = threading.Event()

    def on_status(heartbeat: Heartbeat) -> None:
        if heartbeat.name == "rlrws-warner" and heartbeat.state != "stopping":
            seen.append(heartbeat.ready)
            got_one.set()

    hub_node.watch_status(on_status)
    settings = warner_main.WarnerAppSettings.model_validate(
        {
            "node": {
                "name": "rlrws-warner",
                "time_mode": "realtime",
                "epoch_unix_s": 0.0,
                "bus": {"run_id": hub.run_id, "endpoints": list(hub.endpoints)},
            }
        }
    )
    node, port = warner_main.build(settings)
    runner = threading.Thread(target=node.run, daemon=True)
    try:
        runner.start()
        assert got_one.wait(10.0), "no heartbeat from the warner"
        assert seen[0] is False
        release.set()
        deadline = time.monotonic() + 20.0
        while True not in seen and time.monotonic() < deadline:
            time.sleep(0.02)
        assert seen[-1] is True
        assert seen == sorted(seen)  # never ready, then not ready again
    finally:
        release.set()
        node.stop()
        runner.join(5.0)
        port.close()
        hub_node.close()
