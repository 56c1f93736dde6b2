"""A warner run with its paired unaided run through the rig (hil.run.rig, hil.run.unaided)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from support.lockstep_runs import run_ok

from hil.run.unaided import UnaidedCache
from hil.scenarios import load_scenario
from hil.scenarios.loader import with_fault
from hil.scenarios.model import DriverSpec

pytestmark = [pytest.mark.hil, pytest.mark.processes]

SCENARIO = "platoon-green-to-red"
WHOLE_WINDOW = {"start_s": 15.0}
"""From after the first SPaT (12 s), with the ego braking for the bar, to the end of the run."""


def test_a_steady_false_green_is_worse_than_no_system(tmp_path: Path) -> None:
    # the SPaT's end times are 5 s late: the conflict monitor sees the ends jump where the
    # offset starts (degraded for its stable_s), then the steady offset is plausible and
    # believed: the warner shows the green lasting, and the compliant driver drives on into
    # the red; by the light alone (its unaided form) the same ego stops
    sc = with_fault(
        load_scenario(SCENARIO),
        {"kind": "spat-end-time-offset", **WHOLE_WINDOW},
        f"{SCENARIO} + spat-end-time-offset",
    )
    cache = UnaidedCache(tmp_path / "cache")
    res = run_ok(sc, tmp_path / "run", figure=False, record=False, unaided=cache)
    vs = res.metrics["vs_unaided"]
    fault = res.metrics["faults"][-1]
    assert fault["detected"] is True and fault["time_to_degraded_s"] <= 0.5  # where it starts
    assert fault["false_green_s"] > 0  # and believed once steady
    assert vs["verdict"] == "worse" and vs["worse"] is True
    assert vs["red_light_violation"] == 1 and vs["reason"].startswith("adds a red-light violation")
    assert vs["unaided"]["driver"] == sc.driver.unaided().name
    assert vs["unaided"]["red_light_violation"] is False
    on_disk = json.loads((tmp_path / "run" / "metrics.json").read_text())
    assert on_disk["vs_unaided"] == vs

    # the cached unaided run is the plain run of the unaided driver with no warner, to the
    # byte, and such a run (no warner) has no pair of its own
    key = json.loads((tmp_path / "run" / "run.json").read_text())["unaided_key"]
    assert "key" not in vs["unaided"]  # it changes with the code: run.json's, not a result
    entry = cache.entry(key)
    plain = run_ok(SCENARIO, tmp_path / "plain", warner="none", figure=False, unaided=cache)
    assert "vs_unaided" not in plain.metrics
    assert plain.metrics["driver"] == "compliant"  # the scenario's: it never acts without one
    by_the_light = sc.model_copy(update={"faults": [], "driver": sc.driver.unaided()})
    ref = run_ok(by_the_light, tmp_path / "ref", warner="none", figure=False, unaided=False)
    assert ref.metrics["red_light_violation"] is False
    assert (entry / "trajectory.csv").read_bytes() == (
        tmp_path / "ref" / "trajectory.csv"
    ).read_bytes()
    assert sorted(p.name for p in cache.root.iterdir()) == [key]


def test_a_fault_detected_for_the_whole_window_is_no_worse_with_an_attentive_driver(
    tmp_path: Path,
) -> None:
    # the warner says `degraded` from the RSU's silence on: an attentive driver stops by the
    # light as without the system
    sc = with_fault(
        load_scenario("single-red"), {"kind": "rsu-outage", **WHOLE_WINDOW}, "single-red + outage"
    ).model_copy(update={"driver": DriverSpec(name="human", params={"reliance": "attentive"})})
    res = run_ok(sc, tmp_path / "run", figure=False, record=False, unaided=UnaidedCache(tmp_path))
    assert res.metrics["faults"][-1]["detected"] is True
    assert res.metrics["vs_unaided"]["verdict"] in ("same", "better")
