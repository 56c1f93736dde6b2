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
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Any

from hil.acceptance.manifest import MANIFEST, write_manifest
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
    ET.ElementTree(junit_tree(body)).write(
        out_dir / JUNIT_XML, encoding="utf-8", xml_declaration=True
    )
    return write_manifest(out_dir)


def junit_tree(body: dict[str, Any]) -> ET.Element:
    """One test case per requirement; a failure lists the evidence and checks that failed."""
    reqs = body["requirements"]
    suite = ET.Element(
        "testsuite",
        name=f"acceptance.{body['plan']['name']}",
        tests=str(len(reqs)),
        failures=str(sum(not r["passed"] for r in reqs)),
    )
    for req in reqs:
        case = ET.SubElement(suite, "testcase", classname=body["plan"]["name"], name=req["id"])
        if not req["passed"]:
            failure = ET.SubElement(case, "failure", message=req["text"])
            failure.text = "\n".join(_failures(req))
    return suite


def _failures(req: dict[str, Any]) -> list[str]:
    out = []
    for ev in req["evidence"]:
        where = f"{ev['kind']} {ev['name']} ({ev['mode']})"
        if not ev["ran"]:
            out.append(f"{where}: did not run to the end: {ev['error']}")
        out += [
            f"{where}: {c['name']}: {c['metric']} = {c['value']} (limit {c['op']} {c['limit']})"
            for c in ev["checks"]
            if not c["passed"]
        ]
    return out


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
