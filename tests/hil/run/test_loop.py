"""The closed loop against real libsumo, with a scripted warning source (no warner, no bus)."""

from __future__ import annotations

from pathlib import Path

import pytest
from support.received import received

from hil.judge.oracle import Oracle
from hil.run.loop import NoWarnings, WarningAges, run_loop
from hil.scenarios.loader import load_scenario
from hil.scenarios.model import Scenario
from hil.sim.drivers import MAX_WARNING_AGE_S, make_driver
from hil.sim.sumo import SumoWorld, Truth
from hil.sim.trajectory import TrajectoryWriter, read_trajectory
from hil.sim.warning import ReceivedWarning


class _Scripted:
    """Shows u = 40 (a = -2 m/s^2 for the compliant driver) from t = 5 s on, a new warning
    every step, or (`once`) the one created at t = 5 s from then on; records calls."""

    def __init__(self, once: bool = False) -> None:
        self.steps: list[int] = []
        self.finished = 0
        self.once = once
        self._shown: ReceivedWarning | None = None

    def step(self, k: int, truth: Truth) -> None:
        self.steps.append(k)
        if truth.t_s >= 5.0 and (self._shown is None or not self.once):
            self._shown = received(truth.t_s, 40.0, "yellow", algorithm="x")

    def shown(self) -> ReceivedWarning | None:
        return self._shown

    def clock_s(self, t_s: float) -> float:
        return t_s

    def finish(self) -> None:
        self.finished += 1


def _short(name: str, duration_s: float) -> Scenario:
    return load_scenario(name).model_copy(update={"duration_s": duration_s})


def test_the_driver_acts_on_the_source_s_warning_and_the_rows_show_it(tmp_path: Path) -> None:
    sc = _short("single-red", 12.0)
    source = _Scripted()
    driver = make_driver("compliant", {})
    told: list[tuple[float, float, str]] = []
    with (
        SumoWorld(sc, tmp_path, ego_obeys_signals=driver.obeys_signals) as world,
        TrajectoryWriter(tmp_path / "trajectory.csv") as writer,
    ):
        rows = run_loop(
            world,
            sc.duration_s,
            source,
            driver,
            Oracle(),
            writer,
            progress=lambda *a: told.append(a),
        )
    assert source.steps == list(range(120)) and source.finished == 1
    # once a simulated second, with the status of the warning shown, then the end
    assert [round(t) for t, _d, _w in told] == [*range(12), 12]
    assert {d for _t, d, _w in told} == {12.0}
    assert told[0][2] == "starting" and told[6][2] == "warner: ok" and told[-1][2] == ""
    written = read_trajectory(tmp_path / "trajectory.csv")
    assert [(r.t_s, r.u, r.color) for r in written] == [(r.t_s, r.u, r.color) for r in rows]
    before = [r for r in rows if r.t_s < 5.0]
    after = [r for r in rows if r.t_s > 5.5]
    assert before and all(r.u is None and r.color is None for r in before)
    assert after and all(r.u == 40.0 and r.color == "yellow" for r in after)
    assert all(r.a_mps2 == pytest.approx(-2.0, abs=1e-6) for r in after)


def test_the_driver_ignores_a_warning_once_it_is_stale(tmp_path: Path) -> None:
    """One warning at t = 5 s, never renewed: the display keeps showing it, the driver follows
    it while it is at most 1.5 s old and then drives as without a warning."""
    sc = _short("single-red", 12.0)
    driver = make_driver("compliant", {})
    ages = WarningAges()
    with SumoWorld(sc, tmp_path, ego_obeys_signals=driver.obeys_signals) as world:
        rows = run_loop(world, sc.duration_s, _Scripted(once=True), driver, Oracle(), ages=ages)
    assert MAX_WARNING_AGE_S == 1.5
    followed = [r for r in rows if 5.5 < r.t_s < 6.5]
    stale = [r for r in rows if r.t_s > 7.0]
    assert followed and all(r.a_mps2 == pytest.approx(-2.0, abs=1e-6) for r in followed)
    assert stale and all(r.u == 40.0 for r in stale)  # still on the display
    assert all(r.a_mps2 > -1.0 for r in stale)  # Krauss picks the speed up again
    assert ages.ages_s[0] is None and len(ages.ages_s) == 120
    assert ages.ages_s[-1] == pytest.approx(12.0 - 5.0)  # the last step, t = 12 s


def test_the_loop_ends_when_the_ego_has_left_the_network(tmp_path: Path) -> None:
    sc = _short("single-red", 90.0)
    driver = make_driver("red-runner", {})  # runs the red, off the network at 73.8 s
    with SumoWorld(sc, tmp_path, ego_obeys_signals=driver.obeys_signals) as world:
        oracle = Oracle()
        rows = run_loop(world, sc.duration_s, NoWarnings(), driver, oracle)
        left_s = world.time_s
    assert rows and all(r.u is None for r in rows)
    assert oracle.result().red_light_violation
    assert left_s < 75.0
