"""A fault kind from outside the project (`tests/plugins/tiny_fault.py`): one class and one
entry point make it a kind a scenario can name, validated at load and handed to the process
that applies its location, which applies it."""

from __future__ import annotations

import sys
import tomllib
from datetime import datetime, timedelta
from pathlib import Path

import pytest
from support.chain_world import UTC_T0, geometry, signal_truth

from hil.faults import ALL_KINDS, FaultPlan
from hil.run.participants import PARTICIPANTS, RunContext, build_settings
from hil.scenarios import ScenarioError
from hil.scenarios.loader import scenario_from_dict
from hil.scenarios.model import Scenario
from rlrws.messages.faults import RSU, FaultError, FaultSpec
from rsu_sim.rsu import Rsu
from rsu_sim.settings import RsuSettings

PLUGINS = Path(__file__).resolve().parents[2] / "plugins"
BASE = Path(__file__).parents[3] / "hil" / "scenarios" / "builtin" / "single-red.toml"
KIND = "spat-every-nth-lost"


@pytest.fixture
def tiny_fault(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.syspath_prepend(str(PLUGINS))
    monkeypatch.delitem(sys.modules, "tiny_fault", raising=False)


def _scenario(*faults: dict[str, object]) -> Scenario:
    data = tomllib.loads(BASE.read_text())
    return scenario_from_dict({**data, "faults": list(faults)}, "test.toml")


def test_the_kind_is_unknown_without_its_distribution() -> None:
    assert KIND not in ALL_KINDS
    with pytest.raises(ScenarioError, match=f"unknown fault kind '{KIND}'"):
        _scenario({"kind": KIND})


def test_one_class_and_one_entry_point_make_a_kind(tiny_fault: None, tmp_path: Path) -> None:
    kind = ALL_KINDS[KIND]
    assert kind.locations == (RSU,) and kind.target == "none"
    with pytest.raises(ScenarioError, match="params.m: unknown key"):
        _scenario({"kind": KIND, "params": {"m": 3}})
    sc = _scenario({"kind": KIND, "start_s": 5.0, "duration_s": 2.0, "params": {"n": 3}})
    (spec,) = sc.fault_specs()
    assert FaultPlan.of(sc.fault_specs()).share(RSU) == (spec,)
    ctx = RunContext(sc, "lockstep", "run-1", 7999, 0.0, tmp_path)
    settings = build_settings(PARTICIPANTS, ctx)
    rsu = settings["rsu-sim"]
    assert isinstance(rsu, RsuSettings) and rsu.faults == (spec,)
    assert not settings["obu-sim"].faults  # type: ignore[attr-defined]


def test_the_rsu_applies_it(tiny_fault: None) -> None:
    spec = FaultSpec(kind=KIND, start_s=1.0, duration_s=1.0, params={"n": 2})
    settings = RsuSettings.model_validate(
        {"node": {"name": "rsu-sim"}, "geometry_file": "g.json", "faults": [spec.model_dump()]}
    )

    def utc_at(t_s: float) -> datetime:
        return UTC_T0 + timedelta(seconds=t_s)

    rsu = Rsu(settings, geometry(), utc_at)
    sent = []
    for k in range(30):
        t = round(k * 0.1, 9)
        rsu.on_truth(signal_truth(t), t)
        sent.append(rsu.spat_frame(t) is not None)
    assert sent[:10] == [True] * 10 and sent[20:] == [True] * 10
    assert sent[10:20] == [True, False] * 5  # every second SPaT of the window lost


def test_an_entry_point_that_is_no_kind_is_refused(tiny_fault: None) -> None:
    with pytest.raises(FaultError, match="'not-a-kind' .* is not a fault kind"):
        ALL_KINDS["not-a-kind"]
