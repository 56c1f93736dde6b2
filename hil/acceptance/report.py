"""The acceptance report of `rlrws-hil accept`: report.json, report.html, JUnit XML and
`manifest.sha256`, the SHA-256 of every file of the output folder in `sha256sum -c` format
(`hil.acceptance.manifest`; `rlrws-hil accept --verify DIR` names any file changed, gone or
added after the report was written). The manifest covers the report files too, so neither
the evidence nor the verdict can be altered without it showing; the manifest's own hash is
the one number to keep elsewhere (`rlrws-hil accept` prints it), or its signature checked
with the signer's public key (`hil.acceptance.signing`).

report.html (`templates/acceptance_report.html`) gives each requirement's verdict, each
criterion with its measured value and limit in their units (and a criterion on the scenario's
own checks with those checks listed), each run's figure, and for evidence that did not run
to the end (a crashed or silent device under test) an ERROR with the end of the device's log
and a link to it; the environment as a short table, in full in environment.json. It embeds,
under each requirement, the player of what the driver saw in each of its
runs (the run's `player.json`, `hil.writeup.pages.player_section`), so the report shows it
from its file alone."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from hil.acceptance.manifest import MANIFEST, write_manifest
from hil.run.participants import WARNER
from hil.scenarios.metric_names import metric_label
from hil.suite.targets import with_unit
from hil.writeup.junit import REPRO, JunitCase, JunitSuite, check_lines, error_detail, write_junit
from hil.writeup.pages import player_section, render
from hil.writeup.player import read_player
from hil.writeup.run_folder import RUN_FIGURE

REPORT_JSON = "report.json"
REPORT_HTML = "report.html"
JUNIT_XML = "junit.xml"
ENVIRONMENT_JSON = "environment.json"
"""The report's environment in full, beside report.html's short table of it."""
LOGS_DIR = "logs"
"""A run folder's process logs (`hil.run.bus_session`), the device under test's among them."""
LOG_TAIL_LINES = 30
SCENARIO_PASSED = "acceptance.passed"
"""The criterion that a run's own scenario checks all passed: the report lists them."""
EVIDENCE_FILES = (
    "report.html",
    "figure.png",
    "recording.mcap",
    "metrics.json",
    "run.json",
    "replay.json",
    "replay.png",
    "replay_diff.csv",
    "warnings.csv",
    "trajectory.csv",
)
"""The files of an evidence folder the HTML report links to, where they exist."""


def write_report(out_dir: Path, body: dict[str, Any]) -> str:
    """Write the four report files; returns the manifest's own SHA-256."""
    (out_dir / REPORT_JSON).write_text(json.dumps(body, indent=1, sort_keys=True) + "\n")
    environment = json.dumps(body["environment"], indent=1, sort_keys=True) + "\n"
    (out_dir / ENVIRONMENT_JSON).write_text(environment, encoding="utf-8")
    (out_dir / REPORT_HTML).write_text(render_html(out_dir, body), encoding="utf-8")
    write_junit(out_dir / JUNIT_XML, f"acceptance {body['plan']['name']}", junit_suites(body))
    return write_manifest(out_dir)


def junit_suites(body: dict[str, Any]) -> list[JunitSuite]:
    """A suite per requirement (its text and rationale as properties), a case per piece of
    its evidence: an error for one that did not run to the end, a failure naming the
    criteria it failed with their figures."""
    plan = body["plan"]["name"]
    return [
        JunitSuite(
            req["id"],
            [_evidence_case(plan, req, ev) for ev in req["evidence"]],
            {"text": req["text"], "rationale": req["rationale"]},
        )
        for req in body["requirements"]
    ]


def _evidence_case(plan: str, req: dict[str, Any], ev: dict[str, Any]) -> JunitCase:
    where = f"{ev['kind']} {ev['name']} ({ev['mode']})"
    if ev["kind"] == "replay":
        where = f"replay of {Path(ev['name']).name} ({ev['mode']})"
    seed = ev.get("seed")
    properties = {
        "seed": "none (a replay)" if seed is None else str(seed),
        REPRO: ev.get("repro", ""),
        "mode": ev["mode"],
        "folder": ev["folder"],
    }
    head = (f"acceptance.{plan}.{req['id']}", f"{req['id']} {where}")
    wall_s = ev.get("wall_s")
    if not ev["ran"]:
        reason = ev["error"] or "no reason given"
        message = f"{where} did not run to the end: {reason}"
        detail = error_detail(Path(ev["folder"]), reason)
        return JunitCase(*head, "error", wall_s, message, detail, properties)
    failed = check_lines(ev["checks"])
    if failed:
        message = f"{req['text']}: " + "; ".join(failed)
        return JunitCase(*head, "failed", wall_s, message, "\n".join(failed), properties)
    return JunitCase(*head, "passed", wall_s, properties=properties)


def _links(out_dir: Path, folder: str) -> list[tuple[str, str]]:
    """(href, name) of the evidence folder and its files (`EVIDENCE_FILES`), relative to the
    report so the folder opens anywhere."""
    base = Path(folder)
    rel = _rel(out_dir, base)
    return [(f"{rel}/", "folder")] + [
        (f"{rel}/{name}", name) for name in EVIDENCE_FILES if (base / name).is_file()
    ]


def _rel(out_dir: Path, path: Path) -> str:
    return (path.relative_to(out_dir) if path.is_relative_to(out_dir) else path).as_posix()


def _faults(faults: list[dict[str, Any]]) -> list[str]:
    """The faults a requirement adds to its scenarios, one run each, with their windows."""
    items = []
    for f in faults:
        until = "to the end" if f["duration_s"] is None else f"for {f['duration_s']:g} s"
        settings = {"target": f["target"]} if f["target"] is not None else {}
        extra = "".join(f", {k} = {v}" for k, v in {**settings, **f["params"]}.items())
        items.append(f"{f['kind']} from {f['start_s']:g} s {until}{extra}")
    return items


def _players(req_index: int, req: dict[str, Any]) -> list[dict[str, Any]]:
    """The player of each run of a requirement that showed the driver warnings (`section`),
    or why a run has none (`missing`: its player.json does not read)."""
    sections: list[dict[str, Any]] = []
    for ev_index, ev in enumerate(req["evidence"]):
        if ev["kind"] != "run":
            continue
        title = f"{ev['name']} ({ev['mode']}): what the driver saw"
        try:
            data = read_player(Path(ev["folder"]))
        except ValueError as err:
            sections.append({"missing": f"{title}: no player: {err}"})
            continue
        if data is not None and data["warnings"]["t_s"]:
            sections.append({"section": player_section(f"r{req_index}-e{ev_index}", title, data)})
    return sections


def _check_row(check: dict[str, Any], sub: bool = False) -> dict[str, Any]:
    metric = check["metric"]
    return {
        "name": check["name"],
        "metric": metric_label(metric),
        "value": with_unit(check["value"], metric),
        "limit": f"{check['op']} {with_unit(check['limit'], metric)}",
        "verdict": "PASS" if check["passed"] else "FAIL",
        "sub": sub,
    }


def scenario_checks(folder: Path) -> list[dict[str, Any]]:
    """The run's own acceptance checks (its metrics.json), which a criterion on
    `acceptance.passed` sums up in one boolean: listed under it with their figures."""
    try:
        metrics = json.loads((folder / "metrics.json").read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return []
    checks = metrics.get("acceptance", {}).get("checks", []) if isinstance(metrics, dict) else []
    return [c for c in checks if isinstance(c, dict) and {"name", "metric"} <= c.keys()]


def _check_rows(ev: dict[str, Any]) -> list[dict[str, Any]]:
    """The evidence's table rows: each criterion with its measured value and limit, the
    scenario's own checks under a criterion on `acceptance.passed`; one ERROR row for
    evidence that did not run to the end."""
    if not ev["ran"]:
        return [{"name": "did not run to the end", "metric": "", "value": "", "limit": "",
                 "verdict": "ERROR", "sub": False}]  # fmt: skip
    rows = []
    for check in ev["checks"]:
        rows.append(_check_row(check))
        if check["metric"] == SCENARIO_PASSED:
            rows += [_check_row(c, sub=True) for c in scenario_checks(Path(ev["folder"]))]
    if not rows:  # evidence that ran, with no criterion to fail
        rows.append({"name": "no criteria", "metric": "", "value": "", "limit": "",
                     "verdict": "PASS", "sub": False})  # fmt: skip
    return rows


def _error(out_dir: Path, ev: dict[str, Any]) -> dict[str, Any] | None:
    """What a reader needs of evidence that did not run to the end: the reason (the error's
    first line), the rest of the error (a process's exit and its log's end, as the rig saw
    them), and the device under test's log (the run folder's `logs/`): its last
    `LOG_TAIL_LINES` lines and a link, with links to the other processes' logs."""
    if ev["ran"]:
        return None
    reason, _, detail = (ev["error"] or "no reason given").partition("\n")
    logs = Path(ev["folder"]) / LOGS_DIR
    found = sorted(logs.glob("*.log")) if logs.is_dir() else []
    dut = logs / f"{WARNER}.log"
    out: dict[str, Any] = {"reason": reason, "detail": detail.strip(), "log": None}
    out["other_logs"] = [(_rel(out_dir, f), f.name) for f in found if f != dut]
    if dut.is_file():
        lines = dut.read_text(encoding="utf-8", errors="replace").splitlines()
        tail = "\n".join(lines[-LOG_TAIL_LINES:])
        out |= {"log": _rel(out_dir, dut), "log_name": f"{LOGS_DIR}/{dut.name}",
                "tail": tail or "(the log is empty: the process wrote nothing)"}  # fmt: skip
        if out["detail"] in tail:  # the rig's error quoted the same end of the same log
            out["detail"] = ""
    return out


def _figure(out_dir: Path, ev: dict[str, Any]) -> str | None:
    figure = Path(ev["folder"]) / RUN_FIGURE
    return _rel(out_dir, figure) if ev["kind"] == "run" and figure.is_file() else None


def requirement_verdict(req: dict[str, Any]) -> str:
    """PASS; FAIL when a check failed on evidence that ran; else ERROR when evidence did not
    run to the end (a crashed or silent device under test): it could not be judged."""
    if req["passed"]:
        return "PASS"
    ran = [ev for ev in req["evidence"] if ev["ran"]]
    met = all(c["passed"] for ev in ran for c in ev["checks"])
    if met and len(ran) < len(req["evidence"]):
        return "ERROR"
    return "FAIL"


def environment_rows(env: dict[str, Any]) -> list[tuple[str, str]]:
    """The environment as a short table: the code, the warner under test, the plan, Python,
    the machine and the date; every package and setting is in `ENVIRONMENT_JSON`."""
    code, warner, machine = env.get("code", {}), env.get("warner", {}), env.get("machine", {})
    rows = []
    if code:
        dirty = {True: ", with uncommitted changes", False: "", None: ", state unknown"}
        rows.append(
            ("code", f"{code.get('describe')} ({code.get('commit')}{dirty[code.get('dirty')]})")
        )
    if "command" in warner:
        rows.append(("warner under test", f"command: {warner['command']}"))
    elif warner:
        rows.append(
            (
                "warner under test",
                f"{warner.get('name')}, settings SHA-256 {warner.get('config_sha256')}",
            )
        )
    if "plan_sha256" in env:
        rows.append(("plan SHA-256", env["plan_sha256"]))
    if "python" in env:
        packages = ", ".join(f"{k} {v}" for k, v in sorted(env.get("packages", {}).items()))
        rows.append(("software", f"Python {env['python']}; {packages}"))
    if machine:
        system = " ".join(str(machine.get(k)) for k in ("system", "release", "machine"))
        rows.append(("machine", f"{machine.get('node')}: {system}, {machine.get('cpus')} CPUs"))
    if "date_utc" in env:
        rows.append(("date (UTC)", env["date_utc"]))
    return rows


def render_html(out_dir: Path, body: dict[str, Any]) -> str:
    """One section per requirement with its verdict, criteria and linked evidence
    (`templates/acceptance_report.html`)."""
    requirements = [
        {
            "id": req["id"],
            "text": req["text"],
            "rationale": req["rationale"],
            "verdict": requirement_verdict(req),
            "faults": _faults(req.get("faults", [])),
            "evidence": [
                {
                    "title": f"{ev['kind']} {ev['name']} ({ev['mode']})",
                    "rows": _check_rows(ev),
                    "links": _links(out_dir, ev["folder"]),
                    "error": _error(out_dir, ev),
                    "figure": _figure(out_dir, ev),
                    "repro": ev.get("repro"),
                }
                for ev in req["evidence"]
            ],
            "players": _players(req_index, req),
        }
        for req_index, req in enumerate(body["requirements"])
    ]
    return render(
        "acceptance_report.html",
        plan=body["plan"],
        passed=body["passed"],
        verdict="PASSED" if body["passed"] else "FAILED",
        requirements=requirements,
        environment=environment_rows(body["environment"]),
        environment_file=ENVIRONMENT_JSON,
        manifest=MANIFEST,
    )
