"""One error style for every command of `rlrws-hil`: five typical mistakes each (a mistyped
name, a wrong value, a string for a number, an unknown key, an output that cannot be
written), each answered with exit 2 and one line naming what was wrong and, for a name, the
closest known one; no traceback, nothing run."""

from __future__ import annotations

from pathlib import Path

import pytest
from support.cli_errors import assert_refused, cli

from hil.acceptance.plan import PLANS_DIR
from hil.campaign.model import BUILTIN_DIR as CAMPAIGNS_DIR
from hil.scenarios.loader import BUILTIN_DIR as SCENARIOS_DIR


def _files(d: Path) -> dict[str, str]:
    """The inputs the mistakes name: a file where a folder belongs, a folder, broken copies
    of the built-in scenario, plan and campaign, a recording and a hex log."""
    scenario = (SCENARIOS_DIR / "single-red.toml").read_text(encoding="utf-8")
    plan = (PLANS_DIR / "pre-field.toml").read_text(encoding="utf-8")
    campaign = (CAMPAIGNS_DIR / "smoke.toml").read_text(encoding="utf-8")
    files = {
        "file": "a-file.txt",
        "quoted_green": scenario.replace("green_s = 30.0", 'green_s = "30.0"'),
        "misspelt_speed": scenario.replace("speed_mps", "speedd_mps", 1),
        "quoted_limit": plan.replace('op = "<=", limit = 0.0 }', 'op = "<=", limit = "1.25" }', 1),
        "misspelt_scenarios": plan.replace("scenarios = [", "scenaros = [", 1),
        "misspelt_design": campaign.replace('design = "grid"', 'desing = "grid"'),
        "quoted_tolerance": campaign.replace("tolerance = 1.0", 'tolerance = "1.0"'),
        "hex": "1781533800.0 00\n",
    }
    paths = {}
    for name, text in files.items():
        path = d / f"{name}.toml"
        path.write_text(text, encoding="utf-8")
        paths[name] = str(path)
    paths["dir"] = str(d)
    return paths


MISTAKES: dict[str, list[tuple[list[str], str]]] = {
    "run": [
        (["run", "single-rde"], "unknown scenario 'single-rde'; did you mean 'single-red'?"),
        (["run", "single-red", "--seed", "abc"], "argument --seed: not an integer: 'abc'"),
        (["run", "single-red", "--warner", "rlrw"], "invalid choice 'rlrw'; did you mean 'rlrws'?"),
        (["run", "single-red", "--out", "{file}"], "is a file, not a folder"),
        (["run", "{quoted_green}"], "green_s: a number, not the string '30.0'"),
        (["run", "{misspelt_speed}"], "ego.speedd_mps: unknown key; did you mean 'speed_mps'?"),
    ],
    "suite": [
        (["suite", "--scenario", "platoon-rde"], "did you mean 'platoon-red'?"),
        (["suite", "--mode", "lockstpe"], "invalid choice 'lockstpe'; did you mean 'lockstep'?"),
        (["suite", "--out", "{file}"], "argument --out: "),
        (["suite", "--junit", "{dir}"], "is a folder, not a file"),
        (["suite", "--sede", "1"], "unrecognized arguments: --sede 1; did you mean '--seed'?"),
    ],
    "accept": [
        (["accept", "pre-feild", "--out", "{dir}/a"], "did you mean 'pre-field'?"),
        (
            ["accept", "{quoted_limit}", "--out", "{dir}/a"],
            "requirements[PF-NO-ACCEL].criteria[no acceleration advice when a stop is needed]"
            ".limit: a number, not the string '1.25'",
        ),
        (
            ["accept", "{misspelt_scenarios}", "--out", "{dir}/a"],
            "requirements[PF-SAFE].scenaros: unknown key; did you mean 'scenarios'?",
        ),
        (["accept", "pre-field", "--out", "{file}"], "is a file, not a folder"),
        (["accept", "pre-field", "--warner", "baseilne"], "did you mean 'baseline'?"),
    ],
    "campaign": [
        (["campaign", "smokee"], "campaign file not found: smokee; did you mean 'smoke'?"),
        (["campaign", "{misspelt_design}"], "desing: unknown key; did you mean 'design'?"),
        (["campaign", "smoke", "--workers", "two"], "argument --workers: invalid int value"),
        (["campaign", "smoke", "--out", "{file}"], "is a file, not a folder"),
        (["campaign", "{quoted_tolerance}"], "tolerance: a number, not the string '1.0'"),
    ],
    "import": [
        (["import", "--out", "{dir}/d.mcap"], "nothing to import"),
        (["import", "--pcap", "{dir}/no.pcap", "--out", "{dir}/d.mcap"], "cannot read"),
        (["import", "--j2735", "{hex}", "--out", "{dir}"], "is a folder, not a file"),
        (
            ["import", "--j2735", "{hex}", "--out", "{dir}/d.mcap", "--utc-epoch", "today"],
            "not an ISO 8601 time: 'today'",
        ),
        (["import", "--nmae", "{hex}", "--out", "{dir}/d.mcap"], "did you mean '--nmea'?"),
    ],
    "replay": [
        (["replay", "{dir}/none.mcap"], "cannot read recording"),
        (["replay", "{hex}"], "not a replayable recording"),
        (["replay", "{hex}", "--mode", "realtiem"], "did you mean 'realtime'?"),
        (["replay", "{hex}", "--warner-setting", "noequals"], "expected KEY=VALUE"),
        (["replay", "{hex}", "--out", "{file}"], "is a file, not a folder"),
    ],
    "bench": [
        (["bench", "--json", "{dir}"], "is a folder, not a file"),
        (["bench", "--campain"], "did you mean '--campaign'?"),
        (["bench", "--json"], "expected one argument"),
        (["bench", "--json", "{file}/b.json"], "is a file, not a folder"),
        (["bnech"], "invalid choice 'bnech'; did you mean 'bench'?"),
    ],
}


@pytest.mark.parametrize("command", list(MISTAKES))
def test_five_typical_mistakes_get_one_line_and_exit_2(command: str, tmp_path: Path) -> None:
    files = _files(tmp_path)
    for argv, expected in MISTAKES[command]:
        code, stderr = cli([arg.format(**files) for arg in argv])
        assert_refused(code, stderr)
        assert expected in stderr, (argv, stderr)
