"""Runs started warm (`hil.campaign.warm_runs`), as the suite, acceptance and the tests start
them: the files of a cold run to the byte, the run's own errors raised where it was asked."""

from __future__ import annotations

import os
import sys
from pathlib import Path

import pytest

from hil.campaign.warm_runs import WarmRuns
from hil.run.rig import run_scenario
from hil.scenarios import load_scenario

pytestmark = pytest.mark.processes
COMPARED = ("metrics.json", "trajectory.csv", "warnings.csv")


def test_a_warm_run_gives_the_files_of_a_cold_one(tmp_path: Path) -> None:
    scenario = load_scenario("single-red").model_copy(update={"duration_s": 20.0})
    options = {"warner": "rlrws", "driver": None, "mode": "lockstep", "seed": None}
    cold = run_scenario(scenario, out_dir=tmp_path / "cold", unaided=False, **options)
    with WarmRuns() as warm:
        hot = warm(scenario, out_dir=tmp_path / "warm", unaided=False, **options)
        with pytest.raises(ValueError, match="mode must be"):
            warm(scenario, out_dir=tmp_path / "bad", unaided=False, **{**options, "mode": "x"})
    assert cold.ok and hot.ok, (cold.error, hot.error)
    assert hot.metrics == cold.metrics
    for name in COMPARED:
        assert (tmp_path / "warm" / name).read_bytes() == (tmp_path / "cold" / name).read_bytes()
    warner_log = (tmp_path / "warm" / "logs" / "rlrws-warner.log").read_text()
    assert "algorithm rlrws" in warner_log  # its own process, with its own log


def test_the_server_starts_again_only_for_the_interpreters_own_variables() -> None:
    """Each run takes the caller's environment; only `PYTHON*` (read when an interpreter
    starts, as a plugin's `PYTHONPATH`) needs a new server."""
    with WarmRuns() as warm:
        first = warm._ready(dict(os.environ))
        assert warm._ready({**os.environ, "RLRWS_SOMETHING": "else"}) is first
        again = warm._ready({**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)})
        assert again is not first and again.alive() and not first.alive()
