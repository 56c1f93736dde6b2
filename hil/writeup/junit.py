"""The one JUnit XML writer of the suite, acceptance and campaigns (junitparser), so a CI
server shows every run the same way.

Each run is a test case named for what a person knows it by (a scenario and its variant, a
requirement and its evidence, a campaign point's factor values), never a hash. Its `time` is
the run's wall time where one was recorded. A run judged failed is a `<failure>` whose message
names the failed checks with their figures; a run that could not be judged (a crashed or
silent device under test, a rig that failed) is an `<error>` with the reason and the end of
the log of every process the reason names; a run not run is `<skipped>`. Each case's
properties hold the seed and the command that re-runs it alone (`hil.suite.repro`), and the
re-run command ends a failure's or an error's text too, where a CI page shows it.

The case properties (`<properties>` inside `<testcase>`, as pytest's `record_property`
writes them) are the one thing beyond the Ant/Jenkins JUnit format; tests/hil/writeup/
junit.xsd is that format with them (tests/hil/writeup/test_junit.py).
"""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

from junitparser import Error, Failure, JUnitXml, Properties, Property, Skipped, TestCase, TestSuite

Verdict = Literal["passed", "failed", "error", "skipped"]

LOGS_DIR = "logs"
"""Where a run folder keeps each process's output, `logs/<process>.log` (`hil.run`)."""
LOG_TAIL_LINES = 20
REPRO = "repro"
"""The property of the command that re-runs the case alone."""


@dataclass(frozen=True, slots=True)
class JunitCase:
    """One test case: a run, a requirement's piece of evidence, a target.

    `message`: its first line is the element's message (a failure's failed checks and
    figures, an error's reason, why it was skipped); `detail`: the element's text (a line
    per failed check, the logs' tails); `properties`: the seed, the re-run command
    (`REPRO`), where the run's files are."""

    classname: str
    name: str
    verdict: Verdict
    time_s: float | None
    message: str = ""
    detail: str = ""
    properties: Mapping[str, str] = field(default_factory=dict)


@dataclass(frozen=True, slots=True)
class JunitSuite:
    """A `<testsuite>` of cases, with properties of its own (a requirement's text)."""

    name: str
    cases: Sequence[JunitCase]
    properties: Mapping[str, str] = field(default_factory=dict)


_RESULTS = {"failed": Failure, "error": Error, "skipped": Skipped}


def _case(case: JunitCase) -> TestCase:
    time_s = None if case.time_s is None else round(case.time_s, 3)
    out = TestCase(case.name, case.classname, time_s)
    if case.properties:
        props = Properties()
        for name, value in case.properties.items():
            props.add_property(Property(name, value))
        out.append(props)
    kind = _RESULTS.get(case.verdict)
    if kind is not None:
        result = kind(next(iter(case.message.strip().splitlines()), ""))
        text = case.detail
        if case.verdict != "skipped" and REPRO in case.properties:
            text = f"{text}\n\nre-run alone: {case.properties[REPRO]}".strip()
        result.text = text or None
        out.result = [result]
    return out


def junit_xml(name: str, suites: Sequence[JunitSuite]) -> JUnitXml:
    """The document: `<testsuites name=...>`, a `<testsuite>` per suite, counts and times."""
    root = JUnitXml(name)
    for suite in suites:
        out = TestSuite(suite.name)
        for key, value in suite.properties.items():
            out.add_property(key, value)
        out.add_testcases([_case(c) for c in suite.cases])
        root.add_testsuite(out)
    root.update_statistics()
    return root


def write_junit(path: Path, name: str, suites: Sequence[JunitSuite]) -> Path:
    """Write the document to `path` (its folder made), indented, UTF-8."""
    root = junit_xml(name, suites)
    tree = ET.ElementTree(ET.fromstring(root.tostring()))
    ET.indent(tree)
    path.parent.mkdir(parents=True, exist_ok=True)
    tree.write(path, encoding="utf-8", xml_declaration=True)
    return path


def named_log_tails(folder: Path, reason: str, lines: int = LOG_TAIL_LINES) -> str:
    """The last `lines` lines of the log of every process of `folder` the reason names (a
    crashed or silent device under test, a hub that died) whose log the reason does not
    already quote, each under its path; "" when it names none that left a log."""
    logs = folder / LOGS_DIR
    if not logs.is_dir():
        return ""
    parts = []
    for log in sorted(logs.glob("*.log")):
        named = re.search(rf"(?<![\w-]){re.escape(log.stem)}(?![\w-])", reason)
        if not named or str(log) in reason:
            continue
        text = log.read_text(encoding="utf-8", errors="replace").splitlines()[-lines:]
        parts.append(f"end of {log}:\n" + ("\n".join(text) if text else "(empty)"))
    return "\n\n".join(parts)


def error_detail(folder: Path, reason: str) -> str:
    """An error's text: the reason and the tails of the logs it names (`named_log_tails`)."""
    tails = named_log_tails(folder, reason)
    return f"{reason}\n\n{tails}" if tails else reason


def check_lines(checks: Sequence[Mapping[str, object]]) -> list[str]:
    """A line per failed check: its name, metric, value and limit (`evaluate_acceptance`'s
    checks; an unknown metric's or a wrong type's error after it)."""
    return [
        f"{c['name']}: {c['metric']} = {c['value']} (limit {c.get('op', 'vs')} {c['limit']})"
        + (f": {c['error']}" if c.get("error") else "")
        for c in checks
        if not c["passed"]
    ]
