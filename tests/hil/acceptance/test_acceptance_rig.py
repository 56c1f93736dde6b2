"""The built-in acceptance plans' kinds of requirement through `run_plan` with the real rig
(`hil.run.rig.run_scenario`) and the real replay: a scenario with its own checks, one on the
wall clock, one with a fault added, a replay, and a warner given as a command, so that every
keyword `run_plan` hands on (`warner`, `warner_cmd`, `dut_timeout_s`, the mode, the fault's
outcome) reaches a real run.

The plans are small: the criteria are the built-in `paper` and `pre-field` plans' own (read
from them, so the test follows their changes), on shortened copies of single-red; the full
`pre-field` plan takes minutes and is not run here."""

from __future__ import annotations

import json
import sys
import tomllib
from pathlib import Path
from typing import Any

import pytest
import tomli_w
from support.lockstep_runs import warm_run_fn

from hil.acceptance.plan import Requirement, load_plan
from hil.acceptance.runs import run_plan
from hil.run.participants import WARNER
from hil.scenarios.loader import BUILTIN_DIR

EXAMPLE = Path(__file__).resolve().parents[3] / "examples" / "zenoh_warner" / "warner.py"
COMMAND = f"{sys.executable} {EXAMPLE} --period 0.5"


def _builtin(plan: str, requirement: str) -> Requirement:
    return next(r for r in load_plan(plan)[0].requirements if r.id == requirement)


def _requirement(
    source: Requirement, id_: str, *, skip: tuple[str, ...] = (), **evidence: Any
) -> dict[str, Any]:
    """A requirement of the small plan: the built-in one's text and criteria (less those on a
    metric in `skip`), other evidence."""
    return {
        "id": id_,
        "text": source.text,
        "rationale": source.rationale,
        **evidence,
        "criteria": [c.model_dump() for c in source.criteria if c.metric not in skip],
    }


def _scenario_copy(folder: Path, name: str, duration_s: float, v2x_range_m: float) -> str:
    """single-red as a file of its own: shorter, and with SPaT from further out."""
    text = (BUILTIN_DIR / "single-red.toml").read_text()
    for old, new in (
        ('name = "single-red"', f'name = "{name}"'),
        ("duration_s = 70.0", f"duration_s = {duration_s}"),
        ("v2x_range_m = 500.0", f"v2x_range_m = {v2x_range_m}"),
    ):
        assert old in text
        text = text.replace(old, new, 1)
    (folder / f"{name}.toml").write_text(text)
    return f"{name}.toml"


def _write_plan(path: Path, name: str, requirements: list[dict[str, Any]]) -> str:
    plan = {"name": name, "description": "built-in requirement kinds", "requirements": requirements}
    path.write_text(tomli_w.dumps(plan))
    return str(path)


def _evidence(body: dict[str, Any]) -> dict[str, dict[str, Any]]:
    return {e["name"]: e for req in body["requirements"] for e in req["evidence"]}


def _why(body: dict[str, Any]) -> str:
    return json.dumps(
        [(e["name"], e["error"], [c for c in e["checks"] if not c["passed"]])
         for e in _evidence(body).values() if not e["passed"]],
        indent=1,
    )  # fmt: skip


def _registered_plan(folder: Path) -> str:
    """PAPER-SINGLE on single-red, PF-DEADLINE on 8 s of it in realtime, PF-SPAT-FAULTS with
    its first fault on 30 s of it."""
    realtime = _scenario_copy(folder, "single-red-rt", 8.0, 5000.0)
    faulted = _scenario_copy(folder, "single-red-30s", 30.0, 500.0)
    spat_faults = _builtin("pre-field", "PF-SPAT-FAULTS")
    return _write_plan(
        folder / "registered.toml",
        "registered",
        [
            _requirement(_builtin("paper", "PAPER-SINGLE"), "R-PAPER", scenarios=["single-red"]),
            _requirement(
                _builtin("pre-field", "PF-DEADLINE"), "R-DEADLINE", scenarios=[realtime],
                mode="realtime",
            ),
            _requirement(
                spat_faults, "R-FAULT", scenarios=[faulted],
                faults=[spat_faults.faults[0].model_dump(exclude_none=True)],
            ),
        ],
    )  # fmt: skip


def _command_plan(folder: Path, recording: Path) -> str:
    """PF-SAFE's collision criterion on 6 s of single-red (too short for its own checks' stop)
    and a replay of `recording`."""
    short = _scenario_copy(folder, "single-red-6s", 6.0, 5000.0)
    replay = {
        "id": "C-REPLAY",
        "text": "the recording replays into the command",
        "rationale": "a field drive is judged the same way",
        "replays": [str(recording)],
        "criteria": [{"name": "decisions matched", "metric": "decisions", "op": ">=", "limit": 10}],
    }
    safe = _builtin("pre-field", "PF-SAFE")
    return _write_plan(
        folder / "command.toml",
        "command",
        [_requirement(safe, "C-SAFE", scenarios=[short], skip=("acceptance.passed",)), replay],
    )


def _metrics(evidence: dict[str, Any], name: str = "metrics.json") -> dict[str, Any]:
    return json.loads((Path(evidence["folder"]) / name).read_text())


@pytest.mark.hil
def test_the_built_in_plans_kinds_run_through_the_real_rig(tmp_path: Path) -> None:
    body = run_plan(
        _registered_plan(tmp_path), tmp_path / "registered", warner="rlrws", run_fn=warm_run_fn()
    )
    assert body["passed"], _why(body)
    runs = _evidence(body)
    assert {(n, e["mode"]) for n, e in runs.items()} == {
        ("single-red", "lockstep"),
        ("single-red-rt", "realtime"),
        ("single-red-30s+spat-frozen", "lockstep"),
    }
    # the wall clock's measurements exist only in realtime: the mode reached the rig
    rt = _metrics(runs["single-red-rt"])
    assert rt["mode"] == "realtime" and rt["cycle_ms_p99"] is not None
    # the fault was added to the run and its outcome judged
    fault = runs["single-red-30s+spat-frozen"]
    assert [f["kind"] for f in _metrics(fault)["faults"]] == ["spat-frozen"]
    measured = {c["metric"]: c["value"] for c in fault["checks"]}
    assert measured["fault.detected"] is True and 0 <= measured["fault.time_to_degraded_s"] <= 1
    assert body["environment"]["warner"]["name"] == "rlrws"

    # the same kinds with a command as the warner under test: a run and a replay
    recording = Path(runs["single-red"]["folder"]) / "recording.mcap"
    plan = _command_plan(tmp_path, recording)
    cmd_body = run_plan(
        plan,
        tmp_path / "command",
        warner_cmd=COMMAND,
        dut_timeout_s=10.0,
        run_fn=warm_run_fn(),  # as `rlrws-hil accept` runs them
    )
    assert cmd_body["passed"], _why(cmd_body)
    assert cmd_body["environment"]["warner"]["command"] == COMMAND
    cmd_runs = _evidence(cmd_body)
    run = cmd_runs["single-red-6s"]
    assert _metrics(run, "run.json")["warner_cmd"] == COMMAND
    assert _metrics(run)["warner"] == "external" and _metrics(run)["warning_count"] >= 10
    # the replay's warner was the command: its config is the command's (no warner table)
    config_file = Path(cmd_runs[str(recording)]["folder"]) / "config" / f"{WARNER}.toml"
    config = tomllib.loads(config_file.read_text())
    assert "warner" not in config and "node" in config
