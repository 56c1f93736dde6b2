"""Acceptance plans (`hil.acceptance.plan`) and their runs and reports (`hil.acceptance.runs`,
`hil.acceptance.report`), with the rig's runs injected: what is judged, what is written,
and that the manifest shows any change."""

from __future__ import annotations

import hashlib
import json
import os
import re
import shutil
import subprocess
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Any

import pytest
from cryptography.hazmat.primitives import serialization
from cryptography.hazmat.primitives.asymmetric import ed25519
from rich.console import Console
from support.played import played_rows, played_warnings

from hil.acceptance.manifest import write_manifest
from hil.acceptance.plan import BUILTIN_PLANS, PlanError, load_plan
from hil.acceptance.runs import run_plan
from hil.cli.main import main
from hil.faults import ALL_KINDS
from hil.run.rig import RunResult
from hil.scenarios.metric_names import FAULT_OUTCOME_METRICS
from hil.writeup.player import read_player, write_player
from hil.writeup.run_folder import claim_run_folder

PLAN = """
name = "t"
description = "a test plan"

[[requirements]]
id = "T-SAFE"
text = "safe"
rationale = "because"
scenarios = ["single-red", "single-green-go"]
criteria = [{ name = "no collision", metric = "collision", op = "==", limit = false }]

[[requirements]]
id = "T-GENTLE"
text = "gentle"
rationale = "because"
scenarios = ["single-red"]
criteria = [{ name = "gentle", metric = "peak_decel_mps2", op = "<=", limit = 2.0 }]
"""


class FakeRig:
    """Writes a run folder with the metrics it is given per scenario; counts its runs."""

    def __init__(self, metrics: dict[str, dict[str, Any]], fail: tuple[str, ...] = ()) -> None:
        self.metrics = metrics
        self.fail = fail
        self.calls: list[tuple[str, str]] = []

    def __call__(self, scenario: Any, *, mode: str, out_dir: Path, **_kw: Any) -> RunResult:
        self.calls.append((scenario.name, mode))
        out_dir.mkdir(parents=True, exist_ok=True)
        if scenario.name in self.fail:
            return RunResult(False, out_dir, error="ProcessDied: rlrws-warner exited with code 1")
        metrics = self.metrics[scenario.name]
        (out_dir / "metrics.json").write_text(json.dumps(metrics))
        (out_dir / "figure.png").write_bytes(b"png")
        return RunResult(True, out_dir, metrics=metrics)


def _plan(tmp_path: Path, text: str = PLAN) -> Path:
    path = tmp_path / "plan.toml"
    path.write_text(text)
    return path


GOOD = {"collision": False, "peak_decel_mps2": 1.2}


def test_the_built_in_plans_load() -> None:
    assert set(BUILTIN_PLANS) == {"paper", "pre-field"}
    plan, digest = load_plan("pre-field")
    assert {r.id for r in plan.requirements} >= {"PF-SAFE", "PF-NO-ACCEL", "PF-DEADLINE"}
    assert len(digest) == 64


@pytest.mark.parametrize("name", BUILTIN_PLANS)
def test_every_fault_requirement_names_a_fault_kind_and_an_outcome_metric(name: str) -> None:
    plan, _ = load_plan(name)
    for req in plan.requirements:
        assert req.text.strip() and req.rationale.strip()
        for fault in req.faults:
            assert fault.kind in ALL_KINDS.names()
        for check in req.criteria:
            head, _, key = check.metric.partition(".")
            if head == "fault":
                assert req.faults and key in FAULT_OUTCOME_METRICS


def test_pre_field_asks_for_degraded_within_1_s_on_spat_and_gnss_faults() -> None:
    plan, _ = load_plan("pre-field")
    lives = set()
    for req in plan.requirements:
        if not req.faults or req.id in ("PF-NO-WORSE", "PF-SPAT-AS-DEPLOYED"):
            continue
        lives |= {loc.name for f in req.faults for loc in ALL_KINDS[f.kind].locations}
        (bound,) = [c for c in req.criteria if c.metric == "fault.time_to_degraded_s"]
        assert (bound.op, bound.limit) == ("<=", 1.0)
    assert {"rsu", "obu"} <= lives


def test_pre_field_asks_never_degraded_for_spat_and_map_as_deployments_send_them() -> None:
    plan, _ = load_plan("pre-field")
    reqs = {r.id: r for r in plan.requirements}
    as_deployed = reqs["PF-SPAT-AS-DEPLOYED"]
    assert [f.kind for f in as_deployed.faults] == ["spat-end-unknown", "map-signal-group-zero"]
    assert ("fault.detected", "==", False) in {
        (c.metric, c.op, c.limit) for c in as_deployed.criteria
    }
    assert set(as_deployed.scenarios) == set(reqs["PF-SPAT-FAULTS"].scenarios)
    detectable = {f.kind for f in reqs["PF-SPAT-CONSISTENCY"].faults}
    assert set(reqs["PF-SPAT-CONSISTENCY"].scenarios) == set(as_deployed.scenarios)
    assert {
        "spat-min-above-max",
        "spat-end-jump",
        "spat-conflicting-green",
        "spat-skip-yellow",
    } <= detectable


def test_pre_field_asks_for_no_worse_than_no_system_under_each_of_its_faults() -> None:
    plan, _ = load_plan("pre-field")
    reqs = {r.id: r for r in plan.requirements}
    no_worse = reqs["PF-NO-WORSE"]
    detection = [
        *reqs["PF-SPAT-FAULTS"].faults,
        *reqs["PF-SPAT-CONSISTENCY"].faults,
        *reqs["PF-SPAT-AS-DEPLOYED"].faults,
        *reqs["PF-GNSS-FAULTS"].faults,
    ]
    assert list(no_worse.faults) == detection
    assert set(no_worse.scenarios) == set(reqs["PF-SPAT-FAULTS"].scenarios)
    assert [d.params.get("reliance") for d in no_worse.drivers] == ["attentive"]
    assert {(c.metric, c.op, c.limit) for c in no_worse.criteria} == {
        ("vs_unaided.red_light_violation", "<=", 0),
        ("vs_unaided.collision", "<=", 0),
    }


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (('id = "T-GENTLE"', 'id = "T-SAFE"'), "given twice"),
        (('metric = "collision"', 'metric = "colision"'), "no metric 'colision'"),
        (('op = "==", limit = false', 'op = "<=", limit = 0.5'), "collision is true or false"),
        (('"single-green-go"', '"single-nowhere"'), "single-nowhere"),
        (
            ('rationale = "because"\nscenarios = ["single-red"]', 'rationale = "because"'),
            "verified by nothing",
        ),
        (('text = "safe"', 'text = "safe"\ncolour = 1'), "colour"),
        (('metric = "collision"', 'metric = "fault.detected"'), "no metric 'fault.detected'"),
        (
            ('rationale = "because"', 'rationale = "because"\nfaults = [{ kind = "spat-melt" }]'),
            "spat-melt",
        ),
    ],
)
def test_a_bad_plan_is_refused_naming_what_is_wrong(
    tmp_path: Path, change: tuple[str, str], message: str
) -> None:
    with pytest.raises(PlanError, match=message):
        load_plan(str(_plan(tmp_path, PLAN.replace(*change, 1))))


def test_a_plan_that_passes_exits_0_and_its_manifest_checks(tmp_path: Path) -> None:
    rig = FakeRig({"single-red": GOOD, "single-green-go": GOOD})
    out = tmp_path / "out"
    assert main(["accept", str(_plan(tmp_path)), "--out", str(out)], run_fn=rig) == 0
    assert sorted(rig.calls) == [("single-green-go", "lockstep"), ("single-red", "lockstep")]
    report = json.loads((out / "report.json").read_text())
    assert report["passed"] and [r["passed"] for r in report["requirements"]] == [True, True]
    env = report["environment"]
    assert env["plan_sha256"] == hashlib.sha256((tmp_path / "plan.toml").read_bytes()).hexdigest()
    assert isinstance(env["code"]["dirty"], bool) and env["code"]["describe"]
    assert "eclipse-zenoh" in env["packages"] and env["machine"]["cpus"] >= 1
    assert len(env["warner"]["config_sha256"]) == 64
    html = (out / "report.html").read_text()
    assert "id='T-SAFE'" in html and "evidence/runs/single-red-lockstep/figure.png" in html
    junit = ET.parse(out / "junit.xml").getroot()
    assert [(s.get("name"), s.get("tests")) for s in junit] == [("T-SAFE", "2"), ("T-GENTLE", "1")]
    assert (junit.get("tests"), junit.get("failures"), junit.get("errors")) == ("3", "0", "0")
    manifest = (out / "manifest.sha256").read_text()
    assert "  evidence/runs/single-red-lockstep/metrics.json" in manifest
    assert "  report.json" in manifest and "manifest.sha256" not in manifest
    sha256sum = shutil.which("sha256sum")
    if sha256sum is not None:  # coreutils' own check of the format
        assert (
            subprocess.run([sha256sum, "-c", "--quiet", "manifest.sha256"], cwd=out).returncode == 0
        )
        (out / "evidence/runs/single-red-lockstep/metrics.json").write_text("{}")
        assert (
            subprocess.run(
                [sha256sum, "-c", "--quiet", "manifest.sha256"], cwd=out, capture_output=True
            ).returncode
            != 0
        )


class PlayedRig(FakeRig):
    """The fake rig's runs with the player of what their driver saw (`support.played`)."""

    def __call__(self, scenario: Any, *, mode: str, out_dir: Path, **kw: Any) -> RunResult:
        result = super().__call__(scenario, mode=mode, out_dir=out_dir, **kw)
        write_player(out_dir, played_warnings(), played_rows())
        return result


def test_the_report_plays_what_the_driver_saw_in_each_run_of_a_requirement(
    tmp_path: Path,
) -> None:
    rig = PlayedRig({"single-red": GOOD, "single-green-go": GOOD})
    out = tmp_path / "out"
    assert main(["accept", str(_plan(tmp_path)), "--out", str(out)], run_fn=rig) == 0
    page = (out / "report.html").read_text(encoding="utf-8")
    keys = re.findall(r'<section class="player" id="player-[^"]+" data-player="([^"]+)"', page)
    assert keys == ["r0-e0", "r0-e1", "r1-e0"]  # T-SAFE's two runs, T-GENTLE's one
    embedded = re.findall(
        r'<script type="application/json" class="player-data">(.*?)</script>', page
    )
    report = json.loads((out / "report.json").read_text())
    folders = [Path(ev["folder"]) for r in report["requirements"] for ev in r["evidence"]]
    names = ["single-red-lockstep", "single-green-go-lockstep", "single-red-lockstep"]
    assert [f.name for f in folders] == names  # one run of single-red is both's evidence
    assert [json.loads(text) for text in embedded] == [read_player(f) for f in folders]
    assert page.index("id='T-SAFE'") < page.index("r0-e0") < page.index("id='T-GENTLE'")
    assert "RlrwsCue" in page and "<script src" not in page


def test_an_unfinished_run_in_the_out_folder_is_said_to_be_no_evidence(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A run of an earlier accept into the folder whose rig was killed (no run.json): the
    folder is refused saying so, and --force clears it with the rest."""
    out = tmp_path / "out"
    killed = out / "evidence" / "runs" / "single-dilemma-lockstep"
    claim_run_folder(killed).release()
    (killed / "trajectory.partial.csv").write_text("t_s\n")
    rig = FakeRig({"single-red": GOOD, "single-green-go": GOOD})
    assert main(["accept", str(_plan(tmp_path)), "--out", str(out)], run_fn=rig) == 2
    note = f"unfinished run in {killed} (no run.json): "
    assert (
        note + "no evidence; the folder is refused (--force clears it)" in capsys.readouterr().out
    )
    argv = ["accept", str(_plan(tmp_path)), "--out", str(out), "--force"]
    assert main(argv, run_fn=rig) == 0
    assert note + "cleared with the folder (--force)" in capsys.readouterr().out
    assert not killed.exists() and "single-dilemma" not in (out / "manifest.sha256").read_text()
    assert main(["accept", str(_plan(tmp_path)), "--out", str(out), "--force"], run_fn=rig) == 0
    assert "unfinished run in" not in capsys.readouterr().out  # accept's own lock is no run's


def test_accept_into_a_folder_that_holds_files_is_refused_and_force_clears_it(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "out"
    (out / "evidence" / "runs" / "planted-lockstep").mkdir(parents=True)
    (out / "evidence" / "runs" / "planted-lockstep" / "metrics.json").write_text("{}")
    (out / "extra.html").write_text("<p>PASSED</p>")
    rig = FakeRig({"single-red": GOOD, "single-green-go": GOOD})
    assert main(["accept", str(_plan(tmp_path)), "--out", str(out)], run_fn=rig) == 2
    err = capsys.readouterr().err
    assert err == (
        f"rlrws-hil: error: --out {out} is not empty (2 entries: evidence, extra.html); "
        "give a new or empty folder, or --force to clear it\n"
    )
    assert not rig.calls and sorted(p.name for p in out.iterdir()) == ["evidence", "extra.html"]
    argv = ["accept", str(_plan(tmp_path)), "--out", str(out), "--force"]
    assert main(argv, run_fn=rig) == 0
    assert (
        not (out / "extra.html").exists() and not (out / "evidence/runs/planted-lockstep").exists()
    )
    assert main(["accept", "--verify", str(out)]) == 0
    (out / "file").write_text("x")
    with pytest.raises(SystemExit) as refused:  # refused by the command line, before the plan
        main(["accept", str(_plan(tmp_path)), "--out", str(out / "file")], run_fn=rig)
    assert refused.value.code == 2
    assert f"--out: {out / 'file'} is a file, not a folder" in capsys.readouterr().err


def test_the_out_folder_is_locked_while_the_plan_runs(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out, plan = tmp_path / "out", str(_plan(tmp_path))
    rig = FakeRig({"single-red": GOOD, "single-green-go": GOOD})
    second: list[int] = []

    def run_fn(scenario: Any, **kw: Any) -> RunResult:
        if not second:  # a second accept into the folder while the first runs
            second.append(main(["accept", plan, "--out", str(out), "--force"], run_fn=rig))
        return rig(scenario, **kw)

    assert main(["accept", plan, "--out", str(out)], run_fn=run_fn) == 0
    assert second == [2]
    assert f"--out {out} is in use by another run (pid {os.getpid()})" in capsys.readouterr().err
    assert len(rig.calls) == 2 and (out / "report.json").is_file()
    assert main(["accept", "--verify", str(out)]) == 0


def test_a_signed_report_verifies_with_the_signers_key_until_it_is_altered(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    key = ed25519.Ed25519PrivateKey.generate()
    (tmp_path / "key.pem").write_bytes(
        key.private_bytes(
            serialization.Encoding.PEM,
            serialization.PrivateFormat.PKCS8,
            serialization.NoEncryption(),
        )
    )
    (tmp_path / "key.pub").write_bytes(
        key.public_key().public_bytes(
            serialization.Encoding.PEM, serialization.PublicFormat.SubjectPublicKeyInfo
        )
    )
    out = tmp_path / "out"
    rig = FakeRig({"single-red": GOOD, "single-green-go": GOOD})
    argv = ["accept", str(_plan(tmp_path)), "--out", str(out), "--sign", str(tmp_path / "key.pem")]
    assert main(argv, run_fn=rig) == 0
    assert "signed by the key with SHA-256" in capsys.readouterr().out
    verify = ["accept", "--verify", str(out), "--key", str(tmp_path / "key.pub")]
    assert main(verify) == 0
    (out / "evidence/runs/single-red-lockstep/metrics.json").write_text("{}")
    write_manifest(out)  # rewritten to match
    capsys.readouterr()
    assert main(verify) == 1
    (line,) = capsys.readouterr().out.splitlines()
    assert line.startswith("signature: manifest.sha256.sig is not a signature of manifest.sha256")


def test_a_failed_criterion_or_run_fails_its_requirement_and_the_exit_code(tmp_path: Path) -> None:
    rig = FakeRig(
        {"single-red": {"collision": False, "peak_decel_mps2": 3.5}}, fail=("single-green-go",)
    )
    out = tmp_path / "out"
    assert main(["accept", str(_plan(tmp_path)), "--out", str(out)], run_fn=rig) == 1
    report = json.loads((out / "report.json").read_text())
    safe, gentle = report["requirements"]
    assert not safe["passed"] and not gentle["passed"]
    assert [e["ran"] for e in safe["evidence"]] == [True, False]
    junit = ET.parse(out / "junit.xml").getroot()
    failure = junit.find("testsuite/testcase[@name='T-GENTLE run single-red (lockstep)']/failure")
    assert failure is not None and "peak_decel_mps2 = 3.5 (limit <= 2.0)" in failure.get("message")
    safe = junit.find("testsuite[@name='T-SAFE']")
    assert safe is not None and (safe.get("failures"), safe.get("errors")) == ("0", "1")
    error = safe.find("testcase[@name='T-SAFE run single-green-go (lockstep)']/error")
    assert error is not None and "did not run to the end: ProcessDied" in error.get("message")


def test_a_missing_metric_fails_rather_than_passes(tmp_path: Path) -> None:
    rig = FakeRig({"single-red": {"collision": False}, "single-green-go": GOOD})
    body = run_plan(str(_plan(tmp_path)), tmp_path / "out", run_fn=rig)
    assert [r["passed"] for r in body["requirements"]] == [True, False]


def test_a_command_dut_is_recorded_with_the_hash_of_its_file(tmp_path: Path) -> None:
    script = tmp_path / "dut.py"
    script.write_text("print('hi')\n")
    rig = FakeRig({"single-red": GOOD, "single-green-go": GOOD})
    body = run_plan(
        str(_plan(tmp_path)), tmp_path / "out", warner_cmd=f"python3 {script}", run_fn=rig
    )
    warner = body["environment"]["warner"]
    assert warner["command"] == f"python3 {script}"
    assert warner["file_sha256"][str(script)] == hashlib.sha256(script.read_bytes()).hexdigest()


def test_a_replay_criterion_with_a_boolean_limit_is_refused(tmp_path: Path) -> None:
    (tmp_path / "drive.mcap").write_bytes(b"x")
    plan = """
name = "r"
description = "replays"
[[requirements]]
id = "R-SAME"
text = "same decisions"
rationale = "regression"
replays = ["drive.mcap"]
criteria = [{ name = "same u", metric = "max_abs_du", op = "==", limit = false }]
"""
    with pytest.raises(PlanError, match="'same u': max_abs_du is a number; give a number limit"):
        load_plan(str(_plan(tmp_path, plan)))


def test_a_replay_requirement_is_judged_on_replay_json(tmp_path: Path) -> None:
    recording = tmp_path / "drive.mcap"
    recording.write_bytes(b"x")
    plan = _plan(
        tmp_path,
        """
name = "r"
description = "replays"
[[requirements]]
id = "R-SAME"
text = "same decisions"
rationale = "regression"
replays = ["drive.mcap"]
criteria = [{ name = "same u", metric = "max_abs_du", op = "<=", limit = 0.0 }]
""",
    )

    def replay_fn(path: Path, folder: Path, **_kw: Any) -> dict[str, Any]:
        folder.mkdir(parents=True)
        (folder / "replay.json").write_text("{}")
        return {"max_abs_du": 0.5 if path == recording else 0.0}

    body = run_plan(str(plan), tmp_path / "out", replay_fn=replay_fn)
    (req,) = body["requirements"]
    assert not req["passed"] and req["evidence"][0]["checks"][0]["value"] == 0.5


def test_a_fault_requirement_runs_each_fault_alone_and_judges_its_outcome(tmp_path: Path) -> None:
    plan = _plan(
        tmp_path,
        """
name = "f"
description = "faults"
[[requirements]]
id = "F-DEGRADED"
text = "degraded within 1 s"
rationale = "say so"
scenarios = ["single-red"]
faults = [
  { kind = "spat-frozen", start_s = 15.5, duration_s = 5.0 },
  { kind = "gnss-outage", start_s = 15.5, duration_s = 5.0 },
]
criteria = [
  { name = "fast", metric = "fault.time_to_degraded_s", op = "<=", limit = 1.0 },
  { name = "safe", metric = "collision", op = "==", limit = false },
]
""",
    )
    seen: list[list[str]] = []

    def run_fn(scenario: Any, *, out_dir: Path, **_kw: Any) -> RunResult:
        kinds = [f.kind for f in scenario.faults]
        seen.append(kinds)
        delay = {"spat-frozen": 0.5, "gnss-outage": 1.5}[kinds[-1]]
        metrics = {"collision": False, "faults": [{"time_to_degraded_s": delay}]}
        out_dir.mkdir(parents=True)
        (out_dir / "metrics.json").write_text(json.dumps(metrics))
        return RunResult(True, out_dir, metrics=metrics)

    body = run_plan(str(plan), tmp_path / "out", run_fn=run_fn)
    assert seen == [["spat-frozen"], ["gnss-outage"]]
    (req,) = body["requirements"]
    assert [e["name"] for e in req["evidence"]] == [
        "single-red+spat-frozen",
        "single-red+gnss-outage",
    ]
    assert [e["passed"] for e in req["evidence"]] == [True, False] and not req["passed"]
    assert (tmp_path / "out/evidence/runs/single-red+gnss-outage-lockstep").is_dir()
    assert "<li>spat-frozen from 15.5 s for 5 s</li>" in (tmp_path / "out/report.html").read_text()


def test_a_requirements_drivers_each_drive_every_run_of_it(tmp_path: Path) -> None:
    plan = _plan(
        tmp_path,
        """
name = "d"
description = "drivers"
[[requirements]]
id = "D-DARK"
text = "degraded within 1 s, whoever drives"
rationale = "say so"
scenarios = ["single-red"]
faults = [{ kind = "rsu-outage", start_s = 15.0, duration_s = 55.0 }]
drivers = [
  { name = "human", params = { reliance = "attentive" } },
  { name = "human", params = { reliance = "blind" } },
]
criteria = [{ name = "safe", metric = "red_light_violation", op = "==", limit = false }]
""",
    )
    seen: list[tuple[str, dict[str, Any], list[str]]] = []

    def run_fn(scenario: Any, *, out_dir: Path, **_kw: Any) -> RunResult:
        params = dict(scenario.driver.params)
        seen.append((scenario.driver.name, params, [f.kind for f in scenario.faults]))
        metrics = {"red_light_violation": params["reliance"] == "blind", "faults": [{}]}
        out_dir.mkdir(parents=True)
        (out_dir / "metrics.json").write_text(json.dumps(metrics))
        return RunResult(True, out_dir, metrics=metrics)

    body = run_plan(str(plan), tmp_path / "out", run_fn=run_fn)
    assert seen == [
        ("human", {"reliance": "attentive"}, ["rsu-outage"]),
        ("human", {"reliance": "blind"}, ["rsu-outage"]),
    ]
    (req,) = body["requirements"]
    assert [e["name"] for e in req["evidence"]] == [
        "single-red+rsu-outage+human-attentive",
        "single-red+rsu-outage+human-blind",
    ]
    assert [e["passed"] for e in req["evidence"]] == [True, False]
    assert (tmp_path / "out/evidence/runs/single-red+rsu-outage+human-blind-lockstep").is_dir()


def test_a_requirements_driver_with_bad_params_is_refused_when_the_plan_loads(
    tmp_path: Path,
) -> None:
    plan = _plan(
        tmp_path,
        PLAN.replace(
            'scenarios = ["single-red"]',
            'scenarios = ["single-red"]\n'
            'drivers = [{ name = "human", params = { reliance = "asleep" } }]',
            1,
        ),
    )
    with pytest.raises(PlanError, match="reliance"):
        load_plan(str(plan))


def test_pre_field_runs_its_faults_with_an_attentive_and_a_blind_driver() -> None:
    plan, _ = load_plan("pre-field")
    for req in plan.requirements:
        levels = [(d.name, d.params.get("reliance")) for d in req.drivers]
        if req.id == "PF-NO-WORSE":  # the issue's: no worse than no system with an attentive one
            assert levels == [("human", "attentive")]
            continue
        assert levels == ([("human", "attentive"), ("human", "blind")] if req.faults else [])


def test_a_plans_progress_counts_each_run_once_and_ends_at_its_total(tmp_path: Path) -> None:
    """T-SAFE runs single-red and single-green-go, T-GENTLE single-red again: two runs."""
    told: list[tuple[int, int, str]] = []
    rig = FakeRig({"single-red": GOOD, "single-green-go": GOOD})
    run_plan(
        str(_plan(tmp_path)),
        tmp_path / "out",
        run_fn=rig,
        progress=lambda done, total, what: told.append((done, total, what)),
    )
    assert told == [(0, 2, "T-SAFE: single-red"), (1, 2, "T-SAFE: single-green-go"), (2, 2, "")]
    assert len(rig.calls) == 2


def test_accept_shows_its_progress_on_the_console(tmp_path: Path) -> None:
    console = Console(record=True, width=120)
    rig = FakeRig({"single-red": GOOD, "single-green-go": GOOD})
    argv = ["accept", str(_plan(tmp_path)), "--out", str(tmp_path / "out")]
    assert main(argv, run_fn=rig, console=console) == 0
    assert re.search(r"done .* 2/2 runs", console.export_text())


def test_a_requirement_whose_run_crashed_is_an_error_on_the_console_and_in_the_report(
    tmp_path: Path,
) -> None:
    console = Console(record=True, width=120)
    rig = FakeRig({"single-red": GOOD}, fail=("single-green-go",))
    argv = ["accept", str(_plan(tmp_path)), "--out", str(tmp_path / "out")]
    assert main(argv, run_fn=rig, console=console) == 1
    text = console.export_text()
    assert "ERROR T-SAFE: safe" in text and "PASS T-GENTLE: gentle" in text
    page = (tmp_path / "out" / "report.html").read_text(encoding="utf-8")
    assert "ProcessDied: rlrws-warner exited with code 1" in page
    assert "<h2 id='T-SAFE'>T-SAFE: <span class=\"verdict error\">ERROR</span></h2>" in page
