"""single-red-two-rsus end to end: a second RSU in radio range changes nothing.

The issue's finding: with a second, legitimate RSU 1 km away every warning was `no_spat`. Both
scenarios run here in lockstep with their real processes; the two-RSU run must be single-red's
to the byte (trajectory and warnings), with both intersections held and the matched one used.

The second RSU broadcasts as the rig's own, faults of the air included: an air fault that
names no RSU acts on each RSU's air link (on a stream of its own), one naming an RSU
(`air:rsu-east`) on that one's only; the SPaT and MAP faults are the rig's own RSU's.
"""

from __future__ import annotations

import csv
import json
import tomllib
from collections import Counter
from pathlib import Path

import pytest
from mcap.reader import make_reader
from support.lockstep_runs import run_ok
from support.recordings import decoded_recording
from support.shared_runs import SharedRuns

from hil.faults import FaultPlan
from hil.run.participants import PARTICIPANTS, RunContext, build_settings, extra_rsu
from hil.scenarios import ScenarioError
from hil.scenarios.loader import scenario_from_dict
from hil.scenarios.model import Scenario
from hil.world.reference import INTERSECTION_ID
from rlrws.messages.faults import AIR, instance_seed
from rsu_sim.settings import RsuSettings

TWO_RSUS = Path(__file__).parents[3] / "hil" / "scenarios" / "builtin" / "single-red-two-rsus.toml"


@pytest.fixture(scope="module")
def runs(shared_runs: SharedRuns) -> dict[str, Path]:
    return {
        "one": shared_runs.run_ok("single-red").out_dir,
        "two": shared_runs.run_ok("single-red-two-rsus").out_dir,
    }


def _metrics(run: Path) -> dict[str, object]:
    metrics = json.loads((run / "metrics.json").read_text())
    assert metrics.pop("acceptance")["passed"] is True
    metrics.pop("scenario")
    return metrics


@pytest.mark.hil
def test_the_second_rsu_changes_nothing(runs: dict[str, Path]) -> None:
    for name in ("trajectory.csv", "warnings.csv"):
        assert (runs["two"] / name).read_bytes() == (runs["one"] / name).read_bytes(), name
    assert _metrics(runs["two"]) == _metrics(runs["one"])


@pytest.mark.hil
def test_no_warning_without_spat_while_the_ego_approaches(runs: dict[str, Path]) -> None:
    with (runs["two"] / "warnings.csv").open() as f:
        statuses = [row["status"] for row in csv.DictReader(f)]
    passed = statuses.index("passed")  # the ego is past its bar from here on
    assert "ok" in statuses[:passed] and "no_spat" not in statuses[:passed]


@pytest.mark.hil
def test_both_rsus_are_heard_and_the_matched_intersection_is_used(
    runs: dict[str, Path],
) -> None:
    air: Counter[str] = Counter()
    used: Counter[tuple[str | None, str]] = Counter()
    with decoded_recording(runs["two"]).open("rb") as stream:
        for _schema, channel, msg in make_reader(stream).iter_messages():
            if channel.topic.startswith("/raw/") and channel.topic.endswith("/v2x/air"):
                air[channel.topic.split("/")[2]] += 1
            if channel.topic == "/rlrws-warner/warner/warning":
                warning = json.loads(msg.data)["message"]
                d = warning["diagnostics"]
                used[(d["intersection"], json.dumps(d["intersections_held"]))] += 1
                if warning["status"] == "ok":
                    assert d["intersection"] == str(INTERSECTION_ID)
    assert set(air) == {"rsu-sim", "rsu-east"} and air["rsu-sim"] == air["rsu-east"]
    held_both = json.dumps({"spat": 2, "map": 2})
    assert used[(str(INTERSECTION_ID), held_both)] > 0
    assert {ref for ref, _ in used} == {str(INTERSECTION_ID), None}


def _two_rsus(*faults: dict[str, object]) -> Scenario:
    data = tomllib.loads(TWO_RSUS.read_text())
    return scenario_from_dict({**data, "faults": list(faults)}, "two.toml")


def _rsu_settings(sc: Scenario, tmp_path: Path) -> dict[str, RsuSettings]:
    table = (*PARTICIPANTS, *(extra_rsu(rsu) for rsu in sc.rsus))
    ctx = RunContext(sc, "lockstep", "run-1", 7999, 0.0, tmp_path)
    built = build_settings(table, ctx)
    return {n: s for n, s in built.items() if isinstance(s, RsuSettings)}


def test_every_rsu_gets_the_air_faults_and_those_naming_it(tmp_path: Path) -> None:
    sc = _two_rsus(
        {"kind": "link-loss", "start_s": 10.0, "duration_s": 2.0},  # every RSU's air
        {"kind": "link-latency", "target": "air:rsu-east", "start_s": 20.0},
        {"kind": "link-jitter", "target": "air:rsu-sim", "start_s": 30.0},
        {"kind": "spat-frozen", "start_s": 40.0},  # the rig's own RSU's SPaT
    )
    loss, latency, jitter, frozen = sc.fault_specs()
    rsus = _rsu_settings(sc, tmp_path)
    assert set(rsus) == {"rsu-sim", "rsu-east"}
    own, east = rsus["rsu-sim"], rsus["rsu-east"]
    assert own.faults == (frozen,) and not east.faults
    assert own.air.faults == (loss, jitter)  # the scenario's specs, as before
    east_loss, east_latency = east.air.faults
    assert east_latency == latency
    # the same fault on another RSU's link: its own stream, the rest the scenario's
    assert east_loss.seed == instance_seed(loss.seed, "rsu-east") != loss.seed
    assert east_loss.model_copy(update={"seed": loss.seed}) == loss
    assert own.air.latency_s == east.air.latency_s == 0.150
    assert FaultPlan.of(sc.fault_specs()).share(AIR, "rsu-east") == east.air.faults


def test_without_faults_the_extra_rsu_config_is_the_scenario_link(tmp_path: Path) -> None:
    rsus = _rsu_settings(_two_rsus(), tmp_path)
    assert all(not s.faults and not s.air.faults for s in rsus.values())
    assert "faults" not in rsus["rsu-east"].air.model_fields_set


def test_a_fault_naming_an_rsu_the_run_has_not_is_refused() -> None:
    with pytest.raises(ScenarioError, match=r"'air:rsu-west' names no air of this run"):
        _two_rsus({"kind": "link-loss", "target": "air:rsu-west"})
    with pytest.raises(ScenarioError, match=r"'gnss:rsu-east' names no gnss"):
        _two_rsus({"kind": "link-loss", "target": "gnss:rsu-east"})
    with pytest.raises(ScenarioError, match="is not a link"):
        _two_rsus({"kind": "link-loss", "target": "air:"})


def _created(run: Path, rsu: str) -> list[float]:
    """When each message of `rsu` that reached the air was created (its decoded view)."""
    out = []
    with decoded_recording(run).open("rb") as stream:
        for _schema, _channel, msg in make_reader(stream).iter_messages(topics=[f"/{rsu}/v2x/air"]):
            out.append(round(json.loads(msg.data)["created_s"], 3))
    return out


def _between(times: list[float], start: float, end: float) -> list[float]:
    return [t for t in times if start <= t < end]


@pytest.mark.hil
def test_the_air_faults_act_on_every_rsu_of_a_run(tmp_path: Path) -> None:
    """The defect: an extra RSU got the scenario's link without its faults, so a loss of the
    air silenced the rig's RSU only."""
    sc = _two_rsus(
        {"kind": "link-loss", "start_s": 10.0, "duration_s": 2.0},
        {"kind": "link-loss", "target": "air:rsu-east", "start_s": 20.0, "duration_s": 2.0},
        {"kind": "link-loss", "start_s": 30.0, "duration_s": 5.0, "params": {"loss_p": 0.5}},
    )
    run_ok(sc, tmp_path)
    own, east = _created(tmp_path, "rsu-sim"), _created(tmp_path, "rsu-east")
    for times in (own, east):
        assert not _between(times, 10.0, 12.0)  # the air lost for every RSU
        assert len(_between(times, 8.0, 10.0)) == len(_between(times, 12.0, 14.0)) == 22
    assert not _between(east, 20.0, 22.0) and len(_between(own, 20.0, 22.0)) == 22
    # half lost on each link, each on a stream of its own: not the same messages
    lost_own = set(_between([30.0 + k / 10 for k in range(50)], 30.0, 35.0)) - set(own)
    lost_east = set(_between([30.0 + k / 10 for k in range(50)], 30.0, 35.0)) - set(east)
    assert 10 < len(lost_own) < 40 and 10 < len(lost_east) < 40 and lost_own != lost_east
