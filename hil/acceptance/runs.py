"""`rlrws-hil accept PLAN`: run an acceptance plan against a warner and write the evidence.

Every scenario a plan names is run once per mode (`evidence/runs/<scenario>-<mode>/`, a
complete run folder: metrics, figure, the recording with its decoded channels) and every
recording it names is replayed into the warner under test (`evidence/replays/<n>-<name>/`);
each requirement's criteria are evaluated on each of its pieces of evidence with the scenario
checks' own rules (a null or missing metric fails). A requirement passes when all its evidence
ran and met every criterion. The report (`hil.acceptance.report`) records the environment and
hashes every file.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import os
import platform
import shlex
import shutil
import subprocess
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from datetime import UTC, datetime
from importlib import metadata
from pathlib import Path
from typing import TYPE_CHECKING, Any

from hil.acceptance.out_folder import claim_out_folder
from hil.acceptance.plan import FAULT, Plan, Requirement, load_plan, plan_path, resolve
from hil.judge.metrics import evaluate_acceptance
from hil.run.participants import WARNER
from hil.scenarios.loader import driver_label, load_scenario, with_driver, with_fault
from hil.scenarios.model import DriverSpec, FaultTable
from hil.suite.matrix import RunFn
from hil.suite.progress import StepProgress, no_progress
from hil.suite.repro import replay_command, run_command
from rlrws.common.toml_text import loads_toml

if TYPE_CHECKING:
    from hil.acceptance.signing import PrivateKey

ReplayFn = Callable[..., dict[str, Any]]
PACKAGES = (
    "rlrws-hil",
    "eclipse-zenoh",
    "asn1tools",
    "casadi",
    "numpy",
    "scipy",
    "filterpy",
    "pydantic",
    "mcap",
    "python-can",
    "cantools",
    "eclipse-sumo",
    "libsumo",
    "matplotlib",
)
"""The distributions whose versions the report records (those installed)."""


@dataclass
class Evidence:
    """One run or replay and what the requirement's criteria found in it, with what the
    JUnit file says of it (`hil.acceptance.report`): how long it took (`wall_s`, from the
    call to the rig or the replay to its return), its seed (None: a replay) and the command
    that re-runs it (`repro`)."""

    kind: str
    name: str
    mode: str
    folder: Path
    ok: bool
    error: str | None
    metrics: dict[str, Any] = field(default_factory=dict)
    wall_s: float | None = None
    seed: int | None = None
    repro: str = ""

    def verdict(self, req: Requirement) -> dict[str, Any]:
        checks = evaluate_acceptance(self.metrics, req.criteria)["checks"] if self.ok else []
        return {
            "kind": self.kind,
            "name": self.name,
            "mode": self.mode,
            "folder": str(self.folder),
            "ran": self.ok,
            "error": self.error,
            "checks": checks,
            "passed": self.ok and all(c["passed"] for c in checks),
            "wall_s": self.wall_s,
            "seed": self.seed,
            "repro": self.repro,
        }


def _run_evidence(
    name: str,
    mode: str,
    fault: FaultTable | None,
    driver: DriverSpec | None,
    plan_file: Path,
    out: Path,
    run_fn: RunFn,
    dut: dict[str, Any],
    taken: set[Path],
) -> Evidence:
    scenario = load_scenario(resolve(name, plan_file))
    label = scenario.name
    if fault is not None:
        label = f"{scenario.name}+{fault.kind}"
        scenario = with_fault(scenario, fault.model_dump(), f"{name} + {fault.kind}")
    if driver is not None:
        label = f"{label}+{driver_label(driver)}"
        scenario = with_driver(scenario, driver, f"{name} driven by {driver.name}")
    folder = _free(out / "evidence" / "runs" / f"{label}-{mode}", taken)
    warner = dut.get("warner") or scenario.warner
    started = time.monotonic()
    try:
        result = run_fn(
            scenario,
            warner=warner,
            driver=None,
            mode=mode,
            seed=None,
            out_dir=folder,
            decode=True,  # evidence to open in Foxglove as it is
            **{k: v for k, v in dut.items() if k != "warner"},
        )
    except Exception as exc:  # noqa: BLE001 - a run that raised is evidence that failed
        evidence = Evidence("run", label, mode, folder, False, f"{type(exc).__name__}: {exc}")
    else:
        metrics = dict(result.metrics)
        if fault is not None and metrics.get("faults"):
            metrics[FAULT] = metrics["faults"][-1]
        evidence = Evidence("run", label, mode, folder, result.ok, result.error, metrics)
    evidence.wall_s = round(time.monotonic() - started, 3)
    evidence.seed = scenario.seed
    added = fault is not None or driver is not None
    evidence.repro = _run_repro(name, plan_file, out, mode, scenario.seed, warner, dut, added)
    return evidence


def _run_repro(
    name: str,
    plan_file: Path,
    out: Path,
    mode: str,
    seed: int,
    warner: str,
    dut: dict[str, Any],
    added: bool,
) -> str:
    """The command that re-runs a piece of evidence: `rlrws-hil run` of its scenario, or, for
    one with a fault or a driver added (which `run` cannot add), the plan again."""
    if added:
        argv = ["rlrws-hil", "accept", str(plan_file), "--out", f"{out}-repro"]
        if dut.get("warner_cmd"):
            argv += ["--warner-cmd", dut["warner_cmd"]]
            if dut.get("dut_timeout_s") is not None:
                argv += ["--dut-timeout", f"{dut['dut_timeout_s']:g}"]
        elif dut.get("warner"):
            argv += ["--warner", dut["warner"]]
        return shlex.join(argv)
    return run_command(
        str(resolve(name, plan_file)),
        warner=None if dut.get("warner_cmd") else warner,
        driver=None,
        seed=seed,
        mode=mode,
        warner_cmd=dut.get("warner_cmd"),
        dut_timeout_s=dut.get("dut_timeout_s"),
        decode=True,
    )


def _free(folder: Path, taken: set[Path]) -> Path:
    """`folder`, or `folder-2`, `-3`, ... if another run of the plan took it (one kind with
    other params or another window in another requirement)."""
    found, n = folder, 1
    while found in taken:
        n += 1
        found = folder.with_name(f"{folder.name}-{n}")
    taken.add(found)
    return found


def _replay_evidence(
    index: int, recording: str, plan_file: Path, out: Path, replay_fn: ReplayFn, dut: dict
) -> Evidence:
    path = Path(resolve(recording, plan_file))
    folder = out / "evidence" / "replays" / f"{index}-{path.stem}"
    started = time.monotonic()
    try:
        body = replay_fn(path, folder, **dut)
    except Exception as exc:  # noqa: BLE001 - a replay that failed is evidence that failed
        error = f"{type(exc).__name__}: {exc}"
        evidence = Evidence("replay", str(path), "lockstep", folder, False, error)
    else:
        evidence = Evidence("replay", str(path), "lockstep", folder, True, None, body)
    evidence.wall_s = round(time.monotonic() - started, 3)
    evidence.repro = replay_command(
        str(path),
        warner=dut.get("warner"),
        mode="lockstep",
        warner_cmd=dut.get("warner_cmd"),
        dut_timeout_s=dut.get("dut_timeout_s"),
    )
    return evidence


def git_version(repo: Path) -> dict[str, Any]:
    """`git describe` of the code and whether the tree has uncommitted changes."""

    def git(*args: str) -> str | None:
        try:
            done = subprocess.run(
                ["git", "-C", str(repo), *args], capture_output=True, text=True, timeout=10
            )
        except (OSError, subprocess.TimeoutExpired):
            return None
        return done.stdout.strip() if done.returncode == 0 else None

    status = git("status", "--porcelain", "--untracked-files=no")
    return {
        "describe": git("describe", "--always", "--tags", "--dirty"),
        "commit": git("rev-parse", "HEAD"),
        "dirty": None if status is None else bool(status),
    }


def _file_sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def warner_identity(dut: dict[str, Any], evidence: list[Evidence]) -> dict[str, Any]:
    """The warner under test: its command (and the hash of each file the command names),
    or its name and the hash of the warner settings every run gave it."""
    if dut.get("warner_cmd"):
        argv = shlex.split(dut["warner_cmd"])
        files = {}
        for arg in argv:
            found = arg if Path(arg).is_file() else shutil.which(arg)
            if found:
                files[arg] = _file_sha256(Path(found))
        return {"command": dut["warner_cmd"], "file_sha256": files}
    tables = {}
    for ev in evidence:
        config = ev.folder / "config" / f"{WARNER}.toml"
        if config.is_file():
            tables[ev.name] = loads_toml(config.read_text()).get("warner", {})
    body = json.dumps(tables, sort_keys=True).encode()
    return {
        "name": dut.get("warner") or "each scenario's own",
        "config_sha256": hashlib.sha256(body).hexdigest(),
        "configs": tables,
    }


def environment(
    plan_hash: str, code: dict[str, Any], dut: dict[str, Any], evidence: list[Evidence]
) -> dict[str, Any]:
    """What the report says about where and with what it was made (`code`: `git_version`
    taken before the first run, the code the runs started with)."""
    versions = {}
    for dist in PACKAGES:
        try:
            versions[dist] = metadata.version(dist)
        except metadata.PackageNotFoundError:
            continue
    uname = platform.uname()
    return {
        "code": code,
        "warner": warner_identity(dut, evidence),
        "python": sys.version.split()[0],
        "packages": versions,
        "machine": {
            "system": uname.system,
            "release": uname.release,
            "machine": uname.machine,
            "node": uname.node,
            "cpus": os.cpu_count(),
        },
        "date_utc": datetime.now(UTC).isoformat(timespec="seconds"),
        "plan_sha256": plan_hash,
    }


def run_plan(
    plan_name: str,
    out_dir: Path,
    *,
    warner: str | None = None,
    warner_cmd: str | None = None,
    dut_timeout_s: float | None = None,
    run_fn: RunFn | None = None,
    replay_fn: ReplayFn | None = None,
    force: bool = False,
    signing_key: PrivateKey | None = None,
    progress: StepProgress = no_progress,
) -> dict[str, Any]:
    """Run every piece of evidence of the plan once, judge every requirement, write the
    report; returns report.json's body (`passed`: every requirement passed). `progress` is
    told before each run or replay (done and total count runs and replays; what: the
    requirement's id and the scenario or recording) and once all are done.

    `out_dir` is new or empty (`force`: emptied first) and locked while the plan runs
    (`hil.acceptance.out_folder`); `signing_key`: the manifest is signed with it
    (`hil.acceptance.signing`)."""
    from hil.acceptance.report import write_report
    from hil.acceptance.signing import sign_manifest

    if warner is not None and warner_cmd is not None:
        raise ValueError("--warner and --warner-cmd exclude each other")
    plan, plan_hash = load_plan(plan_name)
    plan_file = plan_path(plan_name)
    if run_fn is None:
        from hil.run.rig import run_scenario as run_fn
    if replay_fn is None:
        from hil.recordings.warner_replay import replay as replay_fn
    dut: dict[str, Any] = {"warner": warner} if warner else {}
    if warner_cmd is not None:
        dut = {"warner_cmd": warner_cmd}
        if dut_timeout_s is not None:
            dut["dut_timeout_s"] = dut_timeout_s
    out_dir = Path(out_dir)
    lock = claim_out_folder(out_dir, force=force)
    try:
        body = _judge_plan(plan, plan_hash, plan_file, out_dir, run_fn, replay_fn, dut, progress)
        write_report(out_dir, body)
        if signing_key is not None:
            sign_manifest(out_dir, signing_key)
    finally:
        lock.release()
    return body


RunKey = tuple[str, str, str, str]
"""What makes two runs of a plan the same run: scenario, mode, fault and driver."""


def _runs_of(
    req: Requirement,
) -> list[tuple[RunKey, str, FaultTable | None, DriverSpec | None]]:
    """The runs a requirement needs, each with its key, in the plan's order."""
    return [
        (
            (
                name,
                req.mode,
                fault.model_dump_json() if fault else "",
                driver.model_dump_json() if driver else "",
            ),
            name,
            fault,
            driver,
        )
        for name in req.scenarios
        for fault, driver in itertools.product(req.faults or (None,), req.drivers or (None,))
    ]


def _judge_plan(
    plan: Plan,
    plan_hash: str,
    plan_file: Path,
    out_dir: Path,
    run_fn: RunFn,
    replay_fn: ReplayFn,
    dut: dict[str, Any],
    progress: StepProgress,
) -> dict[str, Any]:
    """Every piece of evidence of the plan, run once, and every requirement judged on it:
    report.json's body."""
    code = git_version(Path(__file__).resolve().parents[2])
    runs: dict[tuple[str, str, str, str], Evidence] = {}
    taken: set[Path] = set()
    replays: dict[str, Evidence] = {}
    verdicts = []
    wanted = [(req, _runs_of(req), list(req.replays)) for req in plan.requirements]
    total = len({key for _req, keyed, _r in wanted for key, *_ in keyed}) + len(
        {recording for *_x, recordings in wanted for recording in recordings}
    )
    for req, keyed, recordings in wanted:
        pieces = []
        for key, name, fault, driver in keyed:
            if key not in runs:
                progress(len(runs) + len(replays), total, f"{req.id}: {name}")
                runs[key] = _run_evidence(
                    name, req.mode, fault, driver, plan_file, out_dir, run_fn, dut, taken
                )
            pieces.append(runs[key])
        for recording in recordings:
            if recording not in replays:
                progress(len(runs) + len(replays), total, f"{req.id}: replay {recording}")
                replays[recording] = _replay_evidence(
                    len(replays), recording, plan_file, out_dir, replay_fn, dut
                )
            pieces.append(replays[recording])
        judged = [p.verdict(req) for p in pieces]
        verdicts.append(
            {
                "id": req.id,
                "text": req.text,
                "rationale": req.rationale,
                "criteria": [c.model_dump() for c in req.criteria],
                "faults": [f.model_dump() for f in req.faults],
                "evidence": judged,
                "passed": all(j["passed"] for j in judged),
            }
        )
    progress(total, total, "")
    evidence = [*runs.values(), *replays.values()]
    return {
        "schema": "rlrws-hil/acceptance/1",
        "plan": {"name": plan.name, "description": plan.description, "file": str(plan_file)},
        "environment": environment(plan_hash, code, dut, evidence),
        "requirements": verdicts,
        "passed": all(v["passed"] for v in verdicts),
    }
