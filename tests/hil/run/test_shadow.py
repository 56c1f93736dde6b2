"""Shadow warners end to end: the baseline beside the proposed warner, recorded, never shown.

A shadow runs as a warner process of its own on the same bus inputs. It must not change the
run it watches: in lockstep `trajectory.csv` and the driving warner's `warnings.csv` are
byte-identical to the run without it, and `metrics.json` differs only by `shadows`. Its
own `warnings.csv` is a function of the scenario and seed like every lockstep output.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from support.lockstep_runs import run_ok, warm_run_fn
from support.shared_runs import SharedRuns

from hil.scenarios import load_scenario

pytestmark = pytest.mark.hil

SHADOW_CSV = Path("shadow") / "baseline" / "warnings.csv"


@pytest.mark.parametrize("scenario", ["single-red", "platoon-green-to-red"])
def test_a_shadow_changes_nothing_of_the_run_it_watches(
    shared_runs: SharedRuns, scenario: str
) -> None:
    alone = shared_runs.run_ok(scenario)
    watched = shared_runs.run_ok(scenario, shadows=("baseline",))
    for name in ("trajectory.csv", "warnings.csv"):
        assert (watched.out_dir / name).read_bytes() == (alone.out_dir / name).read_bytes()
    metrics = json.loads((watched.out_dir / "metrics.json").read_text())
    shadow = metrics.pop("shadows")["baseline"]
    assert metrics == json.loads((alone.out_dir / "metrics.json").read_text())
    assert watched.metrics["shadows"]["baseline"] == shadow
    assert "shadows" not in alone.metrics
    # the baseline warns (u = 100, red) on the proposed warner's trajectory
    assert shadow["warning_max"] == 100.0 and shadow["first_warning_t_s"] is not None
    assert shadow["warning_count"] == metrics["warning_count"]
    lines = (watched.out_dir / SHADOW_CSV).read_text().splitlines()
    assert lines[0] == "t_s,u,color,status,need" and len(lines) == shadow["warning_count"] + 1
    assert any(",100.000,red," in line for line in lines)


def test_a_shadows_warnings_are_a_function_of_scenario_and_seed(
    tmp_path: Path, shared_runs: SharedRuns
) -> None:
    """Two runs: one that other tests read, one of this test's own."""
    shared = shared_runs.run_ok("single-red", shadows=("baseline",))
    run_ok("single-red", tmp_path, shadows=("baseline",))
    assert (tmp_path / SHADOW_CSV).read_bytes() == (shared.out_dir / SHADOW_CSV).read_bytes()


def test_a_realtime_run_with_a_shadow_completes(tmp_path: Path) -> None:
    scenario = load_scenario("single-red").model_copy(update={"duration_s": 16.0})
    res = warm_run_fn()(
        scenario,
        warner="rlrws",
        driver=None,
        mode="realtime",
        seed=None,
        out_dir=tmp_path,
        shadows=("baseline",),
    )
    assert res.ok, res.error
    shadow = res.metrics["shadows"]["baseline"]
    assert shadow["warning_count"] >= 10  # one warning a second reached the rig
    assert (tmp_path / SHADOW_CSV).exists()
