"""Model in the loop: SUMO with the warner core in-process (libsumo: one world at a time)."""

from __future__ import annotations

import json
import statistics
from collections.abc import Iterable, Sequence
from pathlib import Path

import pytest
from mcap.reader import make_reader
from support.lockstep_runs import run_ok

from hil.run.mil import MilRun, main, run_mil
from hil.run.penetration import WARNINGS_TOPIC, at_share
from hil.scenarios import ScenarioError, load_scenario
from hil.scenarios.model import Scenario
from hil.sim.trajectory import read_trajectory
from rlrws.bus.mcap_format import raw_payload
from rlrws.common.types import VehicleState
from rlrws.core.gate import GatedWarner


@pytest.fixture(scope="module")
def single_red() -> MilRun:
    return run_mil("single-red", "rlrws")


def test_rlrws_stops_the_lone_ego_before_the_red_gently(single_red: MilRun) -> None:
    r = single_red.result
    assert not r.red_light_violation and not r.collision
    assert r.stopped_before_bar and r.stop_gap_m is not None and 0.0 < r.stop_gap_m < 5.0
    assert r.peak_decel_mps2 <= 1.25  # the paper: 72.2 % below SUMO default's 4.5


def test_warning_log_has_one_decision_per_second_and_never_accelerates_on_red(
    single_red: MilRun,
) -> None:
    times = [w.t_s for w in single_red.warnings]
    assert times == pytest.approx([0.1 + k for k in range(len(times))])
    # SPaT is sent from 500 m (t = 12.2 s) and arrives 0.15 s later: no advice before that
    early = [w.status for w in single_red.warnings if w.t_s < 12.3]
    assert set(early) <= {"invalid_input", "no_spat"}
    first = single_red.first_warning_t_s()
    assert first is not None and 12.3 < first < 30.0
    # red until t = 55 s: once slowing for it, no accelerating (negative) warning until the
    # ego cannot reach the bar before the green any more (from 2.6 m: 1.4 s at a_max)
    assert all(w.value > -1.0 for w in single_red.warnings if first <= w.t_s < 53.5)


def test_baseline_warns_as_soon_as_spat_arrives() -> None:
    run = run_mil("single-red", "baseline")
    assert run.first_warning_t_s() == pytest.approx(13.1)
    assert not run.result.red_light_violation and run.result.stopped_before_bar


def test_bad_arguments_name_what_was_wrong() -> None:
    with pytest.raises(ValueError, match="warner"):
        run_mil("single-red", "none")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="latency_s"):
        run_mil("single-red", latency_s=-0.1)
    with pytest.raises(ScenarioError):
        run_mil("no-such-scenario")


def test_command_reports_an_unknown_scenario(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["no-such-scenario"]) == 2
    assert "no-such-scenario" in capsys.readouterr().err


def test_behind_a_slow_platoon_rlrws_warns_before_the_baseline() -> None:
    # platoon-green-to-red: alone the ego would make the yellow; behind the 16.2 m/s platoon
    # it cannot. The baseline only sees its own speed and warns once it has slowed down.
    rlrws = run_mil("platoon-green-to-red", "rlrws")
    baseline = run_mil("platoon-green-to-red", "baseline")
    for run in (rlrws, baseline):
        assert not run.result.red_light_violation and not run.result.collision
    assert rlrws.result.stopped_before_bar
    assert rlrws.result.min_time_headway_s is not None and rlrws.result.min_time_headway_s > 1.0
    assert rlrws.result.peak_decel_mps2 < 2.0
    first, late = rlrws.first_warning_t_s(), baseline.first_warning_t_s()
    assert first is not None and (late is None or first < late - 2.0)


def test_driver_ignoring_the_warning_gets_a_growing_warning_that_turns_red() -> None:
    run = run_mil("single-ignore", "rlrws")
    approach = [w for w in run.warnings if w.status == "ok"]
    values = [w.value for w in approach]
    rising = values[: values.index(max(values)) + 1]
    assert len(rising) >= 5 and all(b > a for a, b in zip(rising, rising[1:], strict=False))
    assert approach[0].color != "red" and approach[len(rising) - 1].color == "red"
    assert not run.result.red_light_violation and run.result.stopped_before_bar


def test_ego_behind_a_platoon_stopping_for_the_red_keeps_its_distance() -> None:
    r = run_mil("platoon-red", "rlrws").result
    assert not r.red_light_violation and not r.collision and r.stopped_before_bar
    assert r.min_time_headway_s is not None and r.min_time_headway_s > 1.0
    assert r.peak_decel_mps2 < 2.0


def test_connected_vehicles_on_the_ego_lane_reach_the_core_and_its_lead_prediction_is_scored(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """flow-red at share 1: the core hears the flow's vehicles on the ego's lane before the bar
    (six at seed 6), never the next lane's nor the cross road's, nearest the bar first; at
    share 0 it hears none. Each prediction with a lead is scored 5 s later."""
    heard: list[tuple[float, ...]] = []
    observe = GatedWarner.observe_connected

    def spy(self: GatedWarner, vehicles: Sequence[VehicleState]) -> None:
        heard.append(tuple(v.x_m for v in vehicles))
        observe(self, vehicles)

    monkeypatch.setattr(GatedWarner, "observe_connected", spy)
    base = load_scenario("flow-red").model_copy(update={"duration_s": 60.0})
    run = run_mil(at_share(base, 1.0))
    assert 3 <= max(len(xs) for xs in heard) <= 6
    assert all(x < 0 for xs in heard for x in xs) and all(list(xs) == sorted(xs) for xs in heard)
    assert run.lead_errors_5s_m and all(0 <= e < 100 for e in run.lead_errors_5s_m)
    heard.clear()
    run_mil(at_share(base, 0.0))
    assert heard and not any(heard)


def _at_link(name: str, duration_s: float, **link: object) -> Scenario:
    """The built-in `name` with its link replaced by `link`, cut to `duration_s`."""
    data = load_scenario(name).model_dump(exclude_unset=True)
    return Scenario.model_validate({**data, "link": link, "duration_s": duration_s})


def _lag_s(samples: Iterable[tuple[float, float | None, float]]) -> float:
    """How far behind the truth the warner holds the ego, in seconds: the median over the
    decisions at speed of (true x - the plan's first x) / speed, from (true x, plan x, speed)."""
    lags = [(x - held) / v for x, held, v in samples if held is not None and v > 5.0]
    assert len(lags) >= 5, lags
    return statistics.median(lags)


def _mil_lag_s(run: MilRun) -> float:
    return _lag_s((w.x_m or 0.0, w.held_x_m, w.speed_mps) for w in run.warnings)


def test_mil_runs_at_the_scenarios_link_latency() -> None:
    """single-red at 0.3 s: the fix the warner holds lags the truth by 0.3 s (0.15 s at the
    built-in's link), and latency_s replaces the scenario's."""
    slow = _at_link("single-red", 30.0, latency_s=0.3)
    assert _mil_lag_s(run_mil(slow)) == pytest.approx(0.3, abs=0.02)
    assert _mil_lag_s(run_mil(slow, latency_s=0.15)) == pytest.approx(0.15, abs=0.02)
    assert _mil_lag_s(run_mil(_at_link("single-red", 30.0))) == pytest.approx(0.15, abs=0.02)


def test_mil_applies_the_links_loss() -> None:
    """A link that loses (or corrupts) every message: the warner never has a fix or a SPaT."""
    for link in ({"loss_p": 1.0}, {"corrupt_p": 1.0}):
        run = run_mil(_at_link("single-red", 20.0, **link))
        assert {w.status for w in run.warnings} == {"invalid_input"}
    half = run_mil(_at_link("single-red", 30.0, loss_p=0.5, seed=3))
    assert {"ok"} <= {w.status for w in half.warnings}


@pytest.mark.hil
def test_a_03_s_link_delays_the_fix_by_03_s_in_mil_and_in_the_rig(tmp_path: Path) -> None:
    """The same scenario at 0.3 s in the rig (lockstep) and in MIL: the warner's plan starts
    where the ego was 0.3 s before, in both."""
    sc = _at_link("single-red", 30.0, latency_s=0.3)
    rig = run_ok(sc, tmp_path / "rig")
    rows = {round(r.t_s, 1): r for r in read_trajectory(rig.out_dir / "trajectory.csv")}
    samples = []
    with (rig.out_dir / "recording.mcap").open("rb") as stream:
        for _, _, msg in make_reader(stream).iter_messages(topics=[WARNINGS_TOPIC]):
            w = json.loads(raw_payload(msg.data))
            row = rows.get(round(w["t_s"], 1))
            if row is not None and w["plan_x_m"]:
                samples.append((row.x_m, w["plan_x_m"][0], row.v_mps))
    rig_lag_s = _lag_s(samples)
    mil_lag_s = _mil_lag_s(run_mil(sc, out_dir=tmp_path / "mil"))
    assert rig_lag_s == pytest.approx(0.3, abs=0.03)
    assert mil_lag_s == pytest.approx(0.3, abs=0.03)
