"""The attack of the security finding on a replay's bus, through real processes: it changes
nothing of a replay, in lockstep, on the wall clock, or as an acceptance plan's replay.

A process that knows a replay's endpoint and run id (from the replayed warner's config, as
anyone on the machine can) tries, as long as the replay runs, to join its bus without
credentials and to publish green SPaTs on the warner's V2X input (the recording's own SPaTs
with every movement turned green) under the replay node's name. In lockstep the replay's
decisions (`replay_diff.csv`, and `replay_warnings.jsonl` but for the solver's time) are
byte-identical to a clean replay's; on the wall clock, where decisions fall at other times
each replay, no decision ever saw a green. Every replay's `bus_refused` counts the refused
handshakes.
"""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest
import tomli_w
from support import bus_attacker
from support.lockstep_runs import run_ok

from hil.acceptance.runs import run_plan
from hil.recordings.warner_replay import (
    DIFF_CSV,
    REPLAY_JSON,
    WARNINGS_JSONL,
    read_recording,
    replay,
)
from hil.scenarios import load_scenario
from rlrws.bus import keys
from rlrws.j2735 import MovementPhaseState, Spat, decode_frame, encode_frame

pytestmark = pytest.mark.hil

GREEN = MovementPhaseState.PROTECTED_MOVEMENT_ALLOWED
TIMED = ("solve_ms",)
"""What a warning says of the solver's wall time, the one field that differs between two
lockstep replays of one recording."""


@pytest.fixture(scope="module")
def recording(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A lockstep rig run of the warner: 6 s of single-red, SPaT from the start."""
    out = tmp_path_factory.mktemp("run")
    scenario = load_scenario("single-red").model_copy(
        update={"duration_s": 6.0, "v2x_range_m": 5000.0}
    )
    run_ok(scenario, out, warner="rlrws")
    return out / "recording.mcap"


def _green(frame: bytes) -> bytes:
    """A recorded SPaT with every movement's phase green, its timing kept."""
    spat = decode_frame(frame)
    assert isinstance(spat, Spat)
    intersections = [
        dataclasses.replace(
            ix,
            states=[
                dataclasses.replace(
                    st, events=[dataclasses.replace(e, phase=GREEN) for e in st.events]
                )
                for st in ix.states
            ],
        )
        for ix in spat.intersections
    ]
    return encode_frame(dataclasses.replace(spat, intersections=intersections))


@pytest.fixture(scope="module")
def green_spats(recording: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The forger's frames: the recording's SPaTs, green."""
    v2x = [data for _t, key, data in read_recording(recording).inputs if key == keys.OBU_V2X]
    spats = [f for f in v2x if isinstance(decode_frame(f), Spat)]
    assert spats
    path = tmp_path_factory.mktemp("forger") / "green.hex"
    path.write_text("\n".join(_green(f).hex() for f in spats[:50]))
    return path


def _attacked(folder: Path, frames: Path, run: Callable[[], Any]) -> dict[str, Any]:
    """`run()` while an attacker without credentials tries to publish `frames` on the bus of
    the replay writing to `folder` until its replay.json is there; the attacker's report."""
    args = [str(folder), str(frames), "none", "--config", "rlrws-warner"]
    args += ["--key", keys.OBU_V2X, "--as", "replay"]
    args += ["--grants-as", "none", "--until", str(folder / REPLAY_JSON)]
    proc = bus_attacker.start(args)
    try:
        run()
        assert (folder / REPLAY_JSON).exists(), "the replay ended without its replay.json"
        out, err = proc.communicate(timeout=60)
    finally:
        proc.kill()
        proc.wait()
    assert proc.returncode == 0, err
    report: dict[str, Any] = json.loads(out)
    return report


def _untimed(folder: Path) -> list[dict[str, Any]]:
    """The replayed decisions, less the solver's wall time."""
    rows = [json.loads(line) for line in (folder / WARNINGS_JSONL).read_text().splitlines()]
    return [{k: v for k, v in row.items() if k not in TIMED} for row in rows]


def _refused(folder: Path) -> int:
    refused: int = json.loads((folder / REPLAY_JSON).read_text())["bus_refused"]["auth_failed"]
    return refused


def _same_decisions(attacked: Path, clean: Path) -> None:
    assert (attacked / DIFF_CSV).read_bytes() == (clean / DIFF_CSV).read_bytes()
    assert _untimed(attacked) == _untimed(clean)


def test_a_lockstep_replay_under_attack_decides_as_a_clean_one(
    recording: Path, green_spats: Path, tmp_path: Path
) -> None:
    clean, attacked = tmp_path / "clean", tmp_path / "attacked"
    replay(recording, clean, warner="rlrws")
    report = _attacked(attacked, green_spats, lambda: replay(recording, attacked, warner="rlrws"))
    _same_decisions(attacked, clean)
    assert not report["connected"] and report["sent"] == 0 and report["attempts"] >= 1
    assert _refused(clean) == 0 and _refused(attacked) >= 1


def test_a_realtime_replay_under_attack_never_sees_a_green(
    recording: Path, green_spats: Path, tmp_path: Path
) -> None:
    out = tmp_path / "attacked"
    report = _attacked(
        out, green_spats, lambda: replay(recording, out, warner="rlrws", mode="realtime")
    )
    phases = {row["diagnostics"].get("phase_now") for row in _untimed(out)}
    assert phases and "G" not in phases, phases
    assert not report["connected"] and report["sent"] == 0 and report["attempts"] >= 1
    assert _refused(out) >= 1


def _plan(folder: Path, recording: Path) -> Path:
    requirement = {
        "id": "R-REPLAY",
        "text": "the recording replays into the warner with the recorded decisions",
        "rationale": "a recorded run is a regression test of the next build",
        "replays": [str(recording)],
        "criteria": [
            {"name": "same decisions", "metric": "color_agreement", "op": ">=", "limit": 1.0}
        ],
    }
    plan = {"name": "replay", "description": "one replay", "requirements": [requirement]}
    path = folder / "plan.toml"
    path.write_text(tomli_w.dumps(plan))
    return path


def test_an_acceptance_replay_under_attack_passes_as_a_clean_one(
    recording: Path, green_spats: Path, tmp_path: Path
) -> None:
    plan = str(_plan(tmp_path, recording))
    clean, attacked = tmp_path / "clean", tmp_path / "attacked"
    assert run_plan(plan, clean, warner="rlrws")["passed"]
    evidence = attacked / "evidence" / "replays" / f"0-{recording.stem}"
    report = _attacked(evidence, green_spats, lambda: run_plan(plan, attacked, warner="rlrws"))
    verdict = json.loads((attacked / "report.json").read_text())
    _same_decisions(evidence, clean / "evidence" / "replays" / f"0-{recording.stem}")
    assert verdict["passed"]
    assert not report["connected"] and report["sent"] == 0
