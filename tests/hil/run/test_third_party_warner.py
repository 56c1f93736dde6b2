"""A warner nobody here wrote, registered by its own entry point (`tests/plugins`), runs
through the model in the loop and through the rig as the unmodified warner process."""

from __future__ import annotations

import json
import os
import sys
from pathlib import Path

import pytest
from support.lockstep_runs import run_ok

from hil.run.mil import run_mil
from hil.scenarios import load_scenario

PLUGINS = Path(__file__).resolve().parents[2] / "plugins"


@pytest.fixture
def tiny_registered(monkeypatch: pytest.MonkeyPatch) -> None:
    """`tiny` on this process's path and on the path of every process the rig starts."""
    monkeypatch.syspath_prepend(str(PLUGINS))
    monkeypatch.delitem(sys.modules, "tiny_warner", raising=False)
    paths = [str(PLUGINS), *filter(None, os.environ.get("PYTHONPATH", "").split(os.pathsep))]
    monkeypatch.setenv("PYTHONPATH", os.pathsep.join(paths))


def test_the_tiny_warner_stops_the_ego_in_the_loop(tiny_registered: None) -> None:
    run = run_mil("single-red", "tiny")
    assert run.warner == "tiny"
    assert not run.result.red_light_violation and not run.result.collision
    assert run.first_warning_t_s() is not None


@pytest.mark.hil
def test_the_tiny_warner_is_the_device_under_test_of_the_rig(
    tiny_registered: None, tmp_path: Path
) -> None:
    result = run_ok("single-red", tmp_path, warner="tiny")
    assert result.metrics["warner"] == "tiny"
    assert result.metrics["red_light_violation"] is False
    config = (tmp_path / "config" / "rlrws-warner.toml").read_text()
    assert 'algorithm = "tiny"' in config
    log = (tmp_path / "logs" / "rlrws-warner.log").read_text()
    assert "algorithm tiny" in log
    assert json.loads((tmp_path / "metrics.json").read_text())["first_warning_t_s"] is not None


def test_the_tiny_warners_own_settings_reach_it_and_only_its_own(tiny_registered: None) -> None:
    """A scenario of the tiny warner takes its own key (`stop_margin_m`) and refuses the
    proposed warner's, naming it."""
    sc = load_scenario("single-red").model_copy(update={"warner": "tiny"})
    tuned = sc.with_warner_settings({"stop_margin_m": 6.0})
    early = run_mil(tuned, "tiny")
    plain = run_mil(sc, "tiny")
    first = [next(w for w in run.warnings if w.value > 0.0) for run in (early, plain)]
    assert first[0].t_s == first[1].t_s and first[0].value > first[1].value  # 6 m, not 3 m short
    with pytest.raises(ValueError, match=r"mpc: unknown key"):
        sc.with_warner_settings({"mpc": {"ref_decel_mps2": 1.0}})
