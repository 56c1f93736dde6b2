"""The acceptance report of `rlrws-hil accept`: report.json, report.html, JUnit XML and
`manifest.sha256`, the SHA-256 of every file of the output folder in `sha256sum -c` format
(`hil.acceptance.manifest`; `rlrws-hil accept --verify DIR` names any file changed, gone or
added after the report was written). The manifest covers the report files too, so neither
the evidence nor the verdict can be altered without it showing; the manifest's own hash is
the one number to keep elsewhere (`rlrws-hil accept` prints it), or its signature checked
with the signer's public key (`hil.acceptance.signing`).

report.html embeds, under each requirement, the player of what the driver saw in each of its
runs (the run's `player.json`, `hil.writeup.pages.player_section`), so the report shows it
from its file alone."""

from __future__ import annotations

import html
import json
from pathlib import Path
from typing import Any

from hil.acceptance.manifest import MANIFEST, write_manifest
from hil.writeup.junit import REPRO, JunitCase, JunitSuite, check_lines, error_detail, write_junit
from hil.writeup.pages import player_head, player_section
from hil.writeup.player import read_player

REPORT_JSON = "report.json"
REPORT_HTML = "report.html"
JUNIT_XML = "junit.xml"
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


def _link(out_dir: Path, folder: str) -> str:
    base = Path(folder)
    rel = base.relative_to(out_dir) if base.is_relative_to(out_dir) else base
    links = [f'<a href="{html.escape(rel.as_posix())}/">folder</a>']
    links += [
        f'<a href="{html.escape((rel / name).as_posix())}">{name}</a>'
        for name in EVIDENCE_FILES
        if (base / name).is_file()
    ]
    return " ".join(links)


def _faults(faults: list[dict[str, Any]]) -> list[str]:
    """The faults a requirement adds to its scenarios, one run each, with their windows."""
    if not faults:
        return []
    items = []
    for f in faults:
        until = "to the end" if f["duration_s"] is None else f"for {f['duration_s']:g} s"
        settings = {"target": f["target"]} if f["target"] is not None else {}
        extra = "".join(f", {k} = {v}" for k, v in {**settings, **f["params"]}.items())
        items.append(
            f"<li>{html.escape(f['kind'])} from {f['start_s']:g} s {until}{html.escape(extra)}</li>"
        )
    return ["<p>Each fault added alone to each scenario (a run each):</p><ul>", *items, "</ul>"]


def _players(req_index: int, req: dict[str, Any]) -> list[str]:
    """The player of each run of a requirement that showed the driver warnings."""
    sections = []
    for ev_index, ev in enumerate(req["evidence"]):
        if ev["kind"] != "run":
            continue
        title = f"{ev['name']} ({ev['mode']}): what the driver saw"
        try:
            data = read_player(Path(ev["folder"]))
        except ValueError as err:
            sections.append(f"<p>{html.escape(title)}: no player: {html.escape(str(err))}</p>")
            continue
        if data is not None and data["warnings"]["t_s"]:
            sections.append(player_section(f"r{req_index}-e{ev_index}", title, data))
    return sections


def render_html(out_dir: Path, body: dict[str, Any]) -> str:
    """One section per requirement with its verdict, criteria and linked evidence."""
    e = html.escape
    plan = body["plan"]
    env = body["environment"]
    verdict = "PASSED" if body["passed"] else "FAILED"
    parts = [
        "<!doctype html><html><head><meta charset='utf-8'>",
        f"<title>Acceptance {e(plan['name'])}: {verdict}</title>",
        "<style>body{font-family:sans-serif;max-width:70em;margin:auto}"
        "table{border-collapse:collapse}td,th{border:1px solid #999;padding:2px 6px}"
        ".pass{color:#070}.fail{color:#b00}</style>",
        player_head(),
        "</head><body>",
        f"<h1>Acceptance plan {e(plan['name'])}: "
        f"<span class='{'pass' if body['passed'] else 'fail'}'>{verdict}</span></h1>",
        f"<p>{e(plan['description'])}</p>",
        "<h2>Environment</h2><pre>" + e(json.dumps(env, indent=1, sort_keys=True)) + "</pre>",
    ]
    for req_index, req in enumerate(body["requirements"]):
        mark = "pass" if req["passed"] else "fail"
        parts += [
            f"<h2 id='{e(req['id'])}'>{e(req['id'])}: "
            f"<span class='{mark}'>{mark.upper()}</span></h2>",
            f"<p>{e(req['text'])}</p><p><i>Rationale:</i> {e(req['rationale'])}</p>",
            *_faults(req.get("faults", [])),
            "<table><tr><th>evidence</th><th>ran</th><th>check</th><th>value</th>"
            "<th>limit</th><th>verdict</th><th>files</th></tr>",
        ]
        for ev in req["evidence"]:
            rows = ev["checks"] or [None]
            for check in rows:
                cells = (
                    [
                        check["name"],
                        str(check["value"]),
                        f"{check['op']} {check['limit']}",
                        "pass" if check["passed"] else "FAIL",
                    ]
                    if check is not None
                    else [ev["error"] or "", "", "", "FAIL"]
                )
                parts.append(
                    f"<tr><td>{e(ev['kind'])} {e(ev['name'])} ({e(ev['mode'])})</td>"
                    f"<td>{'yes' if ev['ran'] else 'no'}</td>"
                    + "".join(f"<td>{e(c)}</td>" for c in cells)
                    + f"<td>{_link(out_dir, ev['folder'])}</td></tr>"
                )
        parts.append("</table>")
        parts += _players(req_index, req)
    parts.append(
        f"<p>Every file of this folder is in {MANIFEST}: <code>rlrws-hil accept --verify "
        "FOLDER</code> names any file changed, missing or added since (<code>sha256sum -c "
        f"{MANIFEST}</code> in the folder: any changed or missing).</p></body></html>"
    )
    return "\n".join(parts)
