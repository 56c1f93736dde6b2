"""`[[faults]]` in scenario files: validated at load against every kind, seeded per fault,
and handed to the process that applies each (no process is started here)."""

from __future__ import annotations

import subprocess
import sys
import tomllib
from pathlib import Path
from typing import Any

import pytest

from hil.faults import ALL_KINDS, FaultPlan
from hil.run.launch import plan_launch
from hil.run.participants import PARTICIPANTS, RunContext, build_settings
from hil.scenarios import ScenarioError, load_scenario
from hil.scenarios.loader import scenario_from_dict
from hil.scenarios.model import Scenario
from rlrws.bus.config import load_settings_file
from rlrws.messages.faults import AIR, GNSS, LOCATIONS, OBU, RSU
from rsu_sim.settings import RsuSettings

BASE = "hil/scenarios/builtin/single-red.toml"


def _scenario(*faults: dict[str, Any], seed: int = 1) -> Scenario:
    data = tomllib.loads(Path(BASE).read_text())
    return scenario_from_dict({**data, "seed": seed, "faults": list(faults)}, "test.toml")


def _error(*faults: dict[str, Any]) -> str:
    with pytest.raises(ScenarioError) as err:
        _scenario(*faults)
    return str(err.value)


def test_an_unknown_kind_is_one_line_naming_it() -> None:
    msg = _error({"kind": "spat-frozn", "start_s": 5.0})
    (line,) = [ln for ln in msg.splitlines() if "faults.0" in ln]
    assert "unknown fault kind 'spat-frozn'" in line and "'spat-frozen'" in line


def test_an_unknown_or_bad_parameter_is_named() -> None:
    assert "params.offset: unknown key" in _error(
        {"kind": "spat-end-time-offset", "params": {"offset": 2.0}}
    )
    assert "loss_p" in _error({"kind": "link-loss", "params": {"loss_p": 1.5}})
    assert "takes no target" in _error({"kind": "spat-frozen", "target": 2})
    assert "is not a link" in _error({"kind": "link-loss", "target": "can"})
    assert "is not a signal group" in _error({"kind": "spat-state-wrong", "target": "2"})
    assert "not before duration_s" in _error({"kind": "rsu-outage", "start_s": 70.0})
    assert "params.offset_s" in _error(
        {"kind": "spat-end-time-offset", "params": {"offset_s": float("nan")}}
    )


def test_link_faults_go_in_faults_not_in_link() -> None:
    data = tomllib.loads(Path(BASE).read_text())
    data["link"] = {"latency_s": 0.15, "faults": [{"kind": "link-loss"}]}
    with pytest.raises(ScenarioError, match=r"\[\[faults\]\]"):
        scenario_from_dict(data, "test.toml")


def test_each_fault_has_its_own_stream_fixed_by_the_seed() -> None:
    faults = ({"kind": "link-loss", "start_s": 1.0}, {"kind": "link-loss", "start_s": 1.0})
    a, b = _scenario(*faults).fault_specs()
    assert a.seed != b.seed
    assert _scenario(*faults).fault_specs() == (a, b)
    assert _scenario(*faults, seed=2).fault_specs()[0].seed != a.seed
    assert a.rng().random() == a.rng().random() != b.rng().random()


def test_every_kind_lives_somewhere_and_validates_its_defaults() -> None:
    for kind in ALL_KINDS.kinds():
        assert kind.locations and set(kind.locations) <= set(LOCATIONS)
        if not kind.target_required:
            _scenario({"kind": kind.name, "start_s": 10.0, "duration_s": 5.0})


def test_the_plan_hands_each_process_its_faults(tmp_path: Path) -> None:
    sc = _scenario(
        {"kind": "spat-frozen", "start_s": 10.0, "duration_s": 5.0},
        {"kind": "link-latency", "start_s": 20.0, "params": {"extra_s": 0.4}},
        {"kind": "link-loss", "target": "gnss", "start_s": 30.0, "duration_s": 1.0},
        {"kind": "range-limit", "start_s": 0.0, "params": {"range_m": 200.0}},
    )
    plan = FaultPlan.of(sc.fault_specs())
    assert [f.kind for f in plan.share(RSU)] == ["spat-frozen"]
    assert [f.kind for f in plan.share(AIR)] == ["link-latency"]
    assert [f.kind for f in plan.share(GNSS)] == ["link-loss"]
    assert [f.kind for f in plan.share(OBU)] == ["range-limit"]
    ctx = RunContext(sc, "lockstep", "run-1", 7999, 0.0, tmp_path)
    launch = plan_launch(PARTICIPANTS, ctx, tmp_path / "config")
    rsu = launch.settings["rsu-sim"]
    assert isinstance(rsu, RsuSettings)
    assert rsu.faults == plan.share(RSU) and rsu.air.faults == plan.share(AIR)
    assert rsu.air.latency_s == 0.150
    # what the process reads back from its config file is what the plan gave it
    again = load_settings_file(RsuSettings, tmp_path / "config" / "rsu-sim.toml")
    assert again.faults == plan.share(RSU) and again.air.faults == plan.share(AIR)
    obu = build_settings(PARTICIPANTS, ctx)["obu-sim"]
    assert obu.faults == plan.share(OBU)  # type: ignore[attr-defined]
    assert obu.gnss.faults == plan.share(GNSS)  # type: ignore[attr-defined]


def test_without_faults_the_configs_are_unchanged(tmp_path: Path) -> None:
    ctx = RunContext(load_scenario("single-red"), "lockstep", "run-1", 7999, 0.0, tmp_path)
    plan_launch(PARTICIPANTS, ctx, tmp_path / "config")
    for name in ("rsu-sim", "obu-sim"):
        assert "faults" not in (tmp_path / "config" / f"{name}.toml").read_text()


def test_a_process_refuses_a_kind_it_does_not_apply() -> None:
    with pytest.raises(ValueError, match="unknown fault kind 'range-limit'"):
        RsuSettings.model_validate(
            {
                "node": {"name": "rsu-sim"},
                "geometry_file": "g.json",
                "faults": [{"kind": "range-limit"}],
            }
        )


def test_docs_faults_describes_every_kind() -> None:
    text = (Path(__file__).parents[3] / "docs" / "faults.md").read_text()
    missing = [k for k in ALL_KINDS.names() if f"`{k}`" not in text]
    assert not missing, missing


def test_the_kinds_list_names_every_kind(capsys: pytest.CaptureFixture[str]) -> None:
    from hil.faults.__main__ import main

    assert main() == 0
    listed = [line.split()[0] for line in capsys.readouterr().out.splitlines() if line[0] != " "]
    assert listed == ALL_KINDS.names()


def test_the_schema_loads_no_simulator_for_what_it_does_not_name() -> None:
    """At run time, as in the import graph: loading scenarios and validating link and rig
    faults imports neither simulator (the registry reads the entry points' metadata and loads
    only the kinds named); an RSU kind loads its class's module and nothing of the RSU's
    process."""
    code = """
import sys, tomllib
from pathlib import Path
from hil.scenarios import load_scenario
from hil.scenarios.loader import scenario_from_dict
load_scenario("single-red-two-rsus")
data = tomllib.loads(Path("hil/scenarios/builtin/single-red.toml").read_text())
faults = [{"kind": "link-loss", "target": "gnss"}, {"kind": "warner-stall", "start_s": 2.0}]
scenario_from_dict({**data, "faults": faults}, "x.toml")
print(sorted(m for m in sys.modules if m.split(".")[0] in ("rsu_sim", "obu_sim")))
scenario_from_dict({**data, "faults": [{"kind": "spat-frozen"}]}, "x.toml")
print(sorted(m for m in sys.modules if m.split(".")[0] in ("rsu_sim", "obu_sim")))
"""
    root = Path(__file__).parents[3]
    out = subprocess.run(
        [sys.executable, "-c", code], cwd=root, check=True, capture_output=True, text=True
    ).stdout.splitlines()
    assert out == ["[]", "['rsu_sim', 'rsu_sim.faults']"]
