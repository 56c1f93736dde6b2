"""SumoWorld against real libsumo. libsumo allows one simulation per process at a time, so
every test opens and closes its own world (sequentially, as pytest runs them)."""

from __future__ import annotations

import json
import math
import shutil
from pathlib import Path

import pytest

from hil.judge.oracle import Oracle, OracleResult
from hil.recordings.sumo_replay import replay_ego
from hil.scenarios.loader import load_scenario
from hil.scenarios.model import Scenario, VehicleSpec
from hil.scenarios.signal import plan_truth
from hil.sim.sumo import SumoWorld, SumoWorldError, Truth
from hil.world import REF_LAT_DEG, REF_LON_DEG, TLS_ID
from rlrws.common.types import Phase
from rlrws.messages.truth import SignalTruth


@pytest.fixture(scope="module")
def build_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return tmp_path_factory.mktemp("world")


def _variant(sc: Scenario, **changes: object) -> Scenario:
    """A validated copy of `sc` with top-level fields replaced."""
    return Scenario.model_validate({**sc.model_dump(), **changes})


def _run(
    world: SumoWorld, accel: float | None = None, until_s: float | None = None
) -> tuple[list[Truth], OracleResult]:
    oracle = Oracle()
    truths: list[Truth] = []
    end_s = until_s if until_s is not None else world.scenario.duration_s
    while world.time_s < end_s - 1e-9:
        truth = world.step()
        oracle.update(truth)
        truths.append(truth)
        world.apply_ego_accel(accel)
    return truths, oracle.result()


def test_sumo_default_stops_before_the_bar_braking_hard_late(
    build_dir: Path, tmp_path: Path
) -> None:
    sc = load_scenario("single-red")
    with SumoWorld(sc, tmp_path, ego_obeys_signals=True, build_dir=build_dir) as world:
        truths, result = _run(world, until_s=50.0)
    assert not result.red_light_violation and not result.collision
    assert result.stopped_before_bar
    assert result.stop_gap_m is not None and 0.0 < result.stop_gap_m < 5.0
    # The paper's comparison: plain Krauss brakes at its full 4.5 m/s^2 on a red approach.
    assert result.peak_decel_mps2 == pytest.approx(4.5, abs=0.05)
    first_brake = next(t for t in truths if t.ego and t.ego.accel_mps2 < -0.1)
    assert first_brake.ego is not None and first_brake.ego.x_m > -80.0  # late


def test_red_runner_violates_and_the_oracle_sees_it(build_dir: Path, tmp_path: Path) -> None:
    sc = load_scenario("single-red")
    with SumoWorld(sc, tmp_path, ego_obeys_signals=False, build_dir=build_dir) as world:
        _, result = _run(world, until_s=40.0)
    assert result.violation is not None
    assert result.violation.signal is Phase.RED
    assert result.violation.speed_mps == pytest.approx(24.6, abs=0.01)
    assert result.violation.t_s == pytest.approx(0.1 + 800.0 / 24.6, abs=0.11)
    assert not result.stopped_before_bar


def test_sumo_signal_matches_the_plan_over_a_cycle(build_dir: Path, tmp_path: Path) -> None:
    sc = _variant(load_scenario("single-green-to-red"), duration_s=95.0)
    with SumoWorld(sc, tmp_path, build_dir=build_dir) as world:
        truths, _ = _run(world, until_s=95.0)
    for truth in truths:
        for sg, group in truth.signal_groups.items():
            planned = sc.signal.group_intervals(sg, truth.t_s)[0]
            assert group.state is planned.state, (truth.t_s, sg)
            assert group.min_end_s == group.likely_end_s == group.max_end_s == planned.end_s
        assert truth.ego_signal is truth.signal_groups[2].state
    states = [t.signal_groups[2].state for t in truths]
    assert states.index(Phase.YELLOW) == 240 and states.index(Phase.RED) == 290  # 24.1, 29.1 s
    # an extra RSU's controller, its plan alone, says what SUMO says for the same plan
    for truth in truths:
        alone = plan_truth(sc.signal, truth.t_s, truth.utc, TLS_ID, 2)
        assert alone == truth.signal_message(), truth.t_s
        assert SignalTruth.from_json(alone.to_json_bytes()) == alone


def test_commanded_accel_is_realised_exactly(build_dir: Path, tmp_path: Path) -> None:
    sc = load_scenario("single-red")
    with SumoWorld(sc, tmp_path, build_dir=build_dir) as world:
        world.step()
        speeds = []
        for _ in range(10):
            assert world.apply_ego_accel(-2.0)
            truth = world.step()
            assert truth.ego is not None
            assert truth.ego.accel_mps2 == pytest.approx(-2.0, abs=1e-6)
            speeds.append(truth.ego.speed_mps)
        assert speeds[-1] == pytest.approx(24.6 - 2.0, abs=1e-6)
        world.apply_ego_accel(-100.0)  # clamped to the ego's emergency deceleration (9)
        truth = world.step()
        assert truth.ego is not None and truth.ego.accel_mps2 == pytest.approx(-9.0, abs=1e-6)
        with pytest.raises(ValueError, match="finite"):
            world.apply_ego_accel(math.nan)


def test_truth_is_geo_referenced_and_json_serialisable(build_dir: Path, tmp_path: Path) -> None:
    sc = load_scenario("platoon-red")
    with SumoWorld(sc, tmp_path, build_dir=build_dir) as world:
        truth = world.step()
    assert truth.ego is not None and truth.lead is not None
    assert truth.ego.x_m == pytest.approx(-800.0, abs=0.01)
    assert truth.lead.id == "lead"
    assert truth.lead.gap_m == pytest.approx(800.0 - 755.7 - 5.0, abs=0.01)  # bumper to bumper
    # 800 m south of the junction centre: latitude lower by ~0.0072 deg, same longitude.
    assert truth.ego.lat_deg == pytest.approx(REF_LAT_DEG - 812.0 / 111_120.0, abs=2e-4)
    assert truth.ego.lon_deg == pytest.approx(REF_LON_DEG, abs=2e-4)
    assert truth.ego.heading_deg == pytest.approx(0.0, abs=0.5)
    signal = json.loads(truth.signal_message().to_json_bytes())
    vehicles = json.loads(truth.vehicles_message().to_json_bytes())
    assert signal["signal_groups"]["2"]["state"] == "R"
    assert {v["id"] for v in vehicles["vehicles"]} >= {"ego", "lead", "platoon4"}
    assert signal["utc"].startswith("2026-06-15T14:30:00.1")


def test_platoon_green_to_red_lead_clears_on_yellow_krauss_ego_runs_red(
    build_dir: Path, tmp_path: Path
) -> None:
    sc = load_scenario("platoon-green-to-red")
    crossed: dict[str, Phase] = {}
    prev: dict[str, float] = {}
    with SumoWorld(sc, tmp_path, ego_obeys_signals=False, build_dir=build_dir) as world:
        while world.time_s < 40.0:
            truth = world.step()
            for v in truth.vehicles:
                if v.x_m is not None and prev.get(v.id, -1.0) < 0.0 <= v.x_m:
                    crossed[v.id] = truth.signal_groups[2].state
                if v.x_m is not None:
                    prev[v.id] = v.x_m
            world.apply_ego_accel(None)
    assert crossed["lead"] is Phase.YELLOW
    assert crossed["ego"] is Phase.RED  # stuck behind the platoon, it cannot clear


def test_keep_safe_gap_false_lets_a_bad_command_collide(build_dir: Path, tmp_path: Path) -> None:
    sc = load_scenario("road-red-queue")
    unsafe = _variant(sc, ego={**sc.ego.model_dump(), "keep_safe_gap": False})
    with SumoWorld(unsafe, tmp_path / "unsafe", build_dir=build_dir) as world:
        _, result = _run(world, accel=0.0, until_s=40.0)
    assert result.collision
    assert result.collisions[0].other_id == "queue5"
    with SumoWorld(sc, tmp_path / "safe", build_dir=build_dir) as world:
        _, result = _run(world, accel=0.0, until_s=40.0)
    assert not result.collision and not result.red_light_violation


def test_second_world_and_bad_placement_are_refused(build_dir: Path, tmp_path: Path) -> None:
    sc = load_scenario("single-red")
    with (
        SumoWorld(sc, tmp_path / "a", build_dir=build_dir),
        pytest.raises(SumoWorldError, match="one simulation per process"),
    ):
        SumoWorld(sc, tmp_path / "b", build_dir=build_dir)
    far = _variant(sc, ego={**sc.ego.model_dump(), "distance_to_stop_bar_m": 990.0})
    with pytest.raises(SumoWorldError, match="does not fit"):
        SumoWorld(far, tmp_path / "c", build_dir=build_dir)
    clash = _variant(
        sc, vehicles=[VehicleSpec(role="lead", distance_to_stop_bar_m=798.0, speed_mps=24.6)]
    )
    with (
        SumoWorld(clash, tmp_path / "d", build_dir=build_dir) as world,
        pytest.raises(SumoWorldError, match="could not insert"),
    ):
        world.step()


def _trace(sc: Scenario, out_dir: Path, build_dir: Path) -> list[str]:
    with SumoWorld(sc, out_dir, build_dir=build_dir) as world:
        out = []
        while world.time_s < 30.0 - 1e-9:
            out.append(world.step().vehicles_message().to_json_bytes().decode())
            world.apply_ego_accel(None)
    return out


def test_same_seed_same_truth_other_seed_other_truth(build_dir: Path, tmp_path: Path) -> None:
    sc = load_scenario("road-red-queue")  # the unknown drivers dawdle (Krauss sigma 0.5)
    first = _trace(sc, tmp_path / "a", build_dir)
    assert _trace(sc, tmp_path / "b", build_dir) == first
    assert _trace(_variant(sc, seed=sc.seed + 1), tmp_path / "c", build_dir) != first


def test_a_copied_run_folder_replays_the_signal_and_the_ego(
    build_dir: Path, tmp_path: Path
) -> None:
    sc = load_scenario("single-red")  # red until 55 s: the program starts 39 s into its cycle
    run_dir = tmp_path / "run"
    recorded: dict[float, tuple[float, str]] = {}
    with SumoWorld(sc, run_dir, build_dir=build_dir) as world:
        while world.time_s < 60.0 - 1e-9:
            truth = world.step()
            assert truth.ego is not None and truth.ego.x_m is not None
            recorded[round(truth.t_s, 1)] = (truth.ego.x_m, str(truth.ego_signal))
            # Not what Krauss would drive: brake to a standstill far out, wait, pull away.
            world.apply_ego_accel(-3.0 if truth.t_s < 56.0 else 2.0)
    copy = tmp_path / "elsewhere" / "copy"
    shutil.copytree(run_dir, copy)
    shutil.rmtree(run_dir)
    config = (copy / "scenario.sumocfg").read_text()
    assert str(tmp_path) not in config and str(build_dir) not in config  # all inside the copy
    replayed = {round(s.t_s, 1): s for s in replay_ego(copy, 60.0)}
    assert set(replayed) == set(recorded)
    for t_s, (x_m, signal) in recorded.items():
        assert replayed[t_s].signal == signal, t_s
        assert replayed[t_s].x_m == pytest.approx(x_m, abs=0.02), t_s
    assert {s for _, s in recorded.values()} == {"R", "G"}
    assert recorded[50.0] == recorded[40.0] and recorded[50.0][0] < -650.0  # stopped far out


def test_the_signal_program_starts_where_the_plan_is_at_t0(build_dir: Path, tmp_path: Path) -> None:
    sc = load_scenario("single-red")
    SumoWorld(sc, tmp_path, build_dir=build_dir, start=False).close()
    program = (tmp_path / "signal.add.xml").read_text()
    position_s = sc.signal.cycle_position_at_t0_s
    assert position_s > 0
    assert f'offset="{sc.signal.cycle_s - position_s:g}"' in program
