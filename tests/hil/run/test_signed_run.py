"""A rig run with signed V2X (`v2x_security = "signed"`): the run's own test PKI, the RSU
and the OBU signing, the warner requiring signatures. Everything verifies, so the run is the
unsigned run: same trajectory, same warnings, byte for byte."""

from __future__ import annotations

import base64
import json
import stat
from pathlib import Path

import pytest
from mcap.reader import make_reader
from support.lockstep_runs import run_ok
from support.recordings import decoded_recording

from hil.run.rig import RunResult
from hil.scenarios import load_scenario
from hil.scenarios.model import Scenario

pytestmark = pytest.mark.hil


def _run(scenario: Scenario, out_dir: Path) -> RunResult:
    return run_ok(scenario, out_dir, warner="rlrws")


def _recorded(out_dir: Path, topic: str) -> list[dict[str, object]]:
    with decoded_recording(out_dir).open("rb") as stream:
        reader = make_reader(stream)
        return [json.loads(m.data) for _, _, m in reader.iter_messages(topics=[topic])]


def test_a_signed_run_verifies_everything_and_is_the_unsigned_run(tmp_path: Path) -> None:
    base = load_scenario("single-red").model_copy(update={"duration_s": 20.0})
    signed = Scenario.model_validate({**base.model_dump(), "v2x_security": "signed"})
    _run(base, tmp_path / "unsigned")
    _run(signed, tmp_path / "signed")
    for name in ("trajectory.csv", "warnings.csv"):
        assert (tmp_path / "signed" / name).read_bytes() == (
            tmp_path / "unsigned" / name
        ).read_bytes(), name
    pki = tmp_path / "signed" / "config" / "pki"
    assert sorted(p.name for p in pki.iterdir()) == [
        "obu.cert",
        "obu.key",
        "root.cert",
        "root.key",
        "rsu.cert",
        "rsu.key",
    ]
    assert all(stat.S_IMODE(p.stat().st_mode) == 0o600 for p in pki.glob("*.key"))
    assert not (tmp_path / "unsigned" / "config" / "pki").exists()
    counters, plain = (
        _recorded(tmp_path / run, "/rlrws-warner/warner/warning")[-1]["message"]["counters"]  # type: ignore[index]
        for run in ("signed", "unsigned")
    )
    # every V2X frame the warner heard (from about 12.8 s, when the ego is in range) verified
    assert counters["v2x.verified"] == counters["v2x.decoded"] == plain["v2x.decoded"] > 50
    assert not [k for k in counters if k.startswith("v2x.security.")], counters
    air = _recorded(tmp_path / "signed", "/raw/rsu-sim/v2x/air")
    assert air and all(base64.b64decode(str(m["data"]))[:2] == b"\x03\x81" for m in air)
    decoded = _recorded(tmp_path / "signed", "/rsu-sim/v2x/air")  # the decoded view unwraps
    assert {m["message"]["messageId"] for m in decoded} == {18, 19}  # type: ignore[index]
