"""A frozen process of a run, through real processes: SIGSTOP from the test, SIGCONT later.

Realtime: a warner stalled for 5 s fails the run's checks on the warning's age, and the driver
never acts on the stale warning. Lockstep: a frozen participant ends the run with an error that
names it as stalled, not as dead.
"""

from __future__ import annotations

import contextlib
import json
import os
import signal
import threading
import time
import tomllib
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import psutil
import pytest
from support.lockstep_runs import warm_run_fn

import hil.run.rig
from hil.run.rig import run_scenario
from hil.scenarios import load_scenario
from hil.sim.drivers import MAX_WARNING_AGE_S
from hil.sim.warning import ReceivedWarning
from rlrws.messages.truth import VehicleTruth

pytestmark = [pytest.mark.hil, pytest.mark.timeout(240)]
WARNER = "rlrws-warner"


def _child(script: str) -> psutil.Process | None:
    for child in psutil.Process().children(recursive=True):
        try:
            if any(script in part for part in child.cmdline()):
                return child
        except psutil.Error:
            continue
    return None


class _Freezer:
    """SIGSTOP the rig's child `script` once `ready()` says so, SIGCONT it `for_s` later (or
    when the test ends). `stopped_at` is the wall time of the SIGSTOP."""

    def __init__(self, script: str, ready: Callable[[], bool], for_s: float) -> None:
        self.script, self.ready, self.for_s = script, ready, for_s
        self.stopped_at: float | None = None
        self.proc: psutil.Process | None = None
        self._done = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _run(self) -> None:
        deadline = time.monotonic() + 120
        while self.proc is None and time.monotonic() < deadline and not self._done.is_set():
            proc = _child(self.script)
            if proc is not None and self.ready():
                self.proc = proc
            else:
                time.sleep(0.05)
        if self.proc is None:
            return
        self.proc.send_signal(signal.SIGSTOP)
        self.stopped_at = time.time()
        self._done.wait(self.for_s)
        self.resume()

    def resume(self) -> None:
        if self.proc is not None:
            with contextlib.suppress(psutil.NoSuchProcess):
                self.proc.send_signal(signal.SIGCONT)

    def close(self) -> None:
        self._done.set()
        self._thread.join(10)
        self.resume()


@pytest.fixture
def freezers() -> Iterator[list[_Freezer]]:
    made: list[_Freezer] = []
    yield made
    for freezer in made:
        freezer.close()


class _Spy:
    """A driver that records every warning it is handed (what the loop let through)."""

    def __init__(self, driver: Any, seen: list[tuple[float, ReceivedWarning | None]]) -> None:
        self._driver = driver
        self.obeys_signals = driver.obeys_signals
        self.sumo_driving = driver.sumo_driving
        self._seen = seen

    def accel(self, now_s: float, ego: VehicleTruth, warning: ReceivedWarning | None) -> Any:
        self._seen.append((now_s, warning))
        return self._driver.accel(now_s, ego, warning)

    def sees_signal(self, now_s: float, ego: VehicleTruth, warning: ReceivedWarning | None) -> Any:
        return self._driver.sees_signal(now_s, ego, warning)


def test_a_realtime_warner_stall_fails_the_run_and_the_driver_ignores_the_stale_warning(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, freezers: list[_Freezer]
) -> None:
    seen: list[tuple[float, ReceivedWarning | None]] = []
    make_driver = hil.run.rig.make_driver
    monkeypatch.setattr(hil.run.rig, "make_driver", lambda n, p: _Spy(make_driver(n, p), seen))
    config = tmp_path / "config" / f"{WARNER}.toml"

    def six_s_in() -> bool:  # t = 6 s on the run's clock: warnings have been coming
        if not config.exists():
            return False
        epoch = tomllib.loads(config.read_text())["node"]["epoch_unix_s"]
        return time.time() >= epoch + 6.0

    freezers.append(_Freezer(WARNER, six_s_in, for_s=5.0))
    scenario = load_scenario("single-red").model_copy(update={"duration_s": 16.0})
    res = run_scenario(
        scenario, warner="rlrws", driver=None, mode="realtime", seed=None, out_dir=tmp_path
    )
    assert freezers[0].stopped_at is not None, "the warner was never stopped"
    assert res.ok, res.error  # 5 s is less than the bus session's lease: the run goes on
    m = res.metrics
    assert m["late_warnings"] > 0 and m["warning_age_ms_p99"] > 1000 * MAX_WARNING_AGE_S
    failed = {c["metric"] for c in m["acceptance"]["checks"] if not c["passed"]}
    assert {"late_warnings", "warning_age_ms_p99"} <= failed
    run = json.loads((tmp_path / "run.json").read_text())
    assert run["status"] == "failed" and "fresh warning" in run["reason"]
    # the driver never got a warning older than the limit (its clock is at or past the step's
    # time), and went without one exactly at the late steps
    got = [(t, w) for t, w in seen if w is not None]
    assert got and all(t - w.created_s <= MAX_WARNING_AGE_S for t, w in got)
    first = next(k for k, (_t, w) in enumerate(seen) if w is not None)
    assert sum(1 for _t, w in seen[first:] if w is None) == m["late_warnings"]


def test_a_frozen_lockstep_participant_is_named_as_stalled(
    tmp_path: Path, freezers: list[_Freezer]
) -> None:
    """SIGSTOP the warner mid-run and leave it stopped: once its bus session's lease runs out
    (the router drops a session that answers no keep-alive, about 10 s), the run fails naming
    it as stalled, which the rig learns from the OS, and not as dead."""
    trajectory = tmp_path / "trajectory.partial.csv"  # while the run runs
    running = lambda: trajectory.exists() and trajectory.stat().st_size > 2000  # noqa: E731
    freezers.append(_Freezer(WARNER, running, for_s=120.0))
    scenario = load_scenario("single-red")
    res = warm_run_fn()(  # the warner a fork, found by its command line (setproctitle)
        scenario, warner="rlrws", driver=None, mode="lockstep", seed=None, out_dir=tmp_path
    )
    assert freezers[0].stopped_at is not None, "the warner was never stopped"
    assert not res.ok and res.error is not None
    assert f"stalled: {WARNER} has not answered grant" in res.error, res.error
    assert "died" not in res.error and "stopped" in res.error
    assert os.path.exists(tmp_path / "trajectory.partial.csv")
