"""One error style for the processes' console scripts (`rlrws-warner`, `rsu-sim`,
`obu-sim`, `rlrws-record`, `rlrws-j2735`): five typical mistakes each (a missing file, a
misspelt key, a string for a number, a file that is not TOML, a mistyped option or name),
each answered with exit 2 and one line naming the file, the key and what was expected; no
traceback, no node started."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import pytest
from support.cli_errors import assert_refused, call

from obu_sim.main import main as obu_main
from rlrws.app.main import main as warner_main
from rlrws.bus.recorder import main as recorder_main
from rlrws.j2735.cli import main as j2735_main
from rsu_sim.main import main as rsu_main

GEOMETRY = Path(__file__).resolve().parents[3] / "examples" / "bench" / "geometry.json"


def _configs(d: Path) -> dict[str, str]:
    texts = {
        "rsu_misspelt": f'geometry_file = "{GEOMETRY}"\nspat_perod_s = 0.1\n[node]\nname = "x"\n',
        "rsu_quoted": f'geometry_file = "{GEOMETRY}"\nspat_period_s = "0.1"\n[node]\nname = "x"\n',
        "obu_misspelt": f'geometry_file = "{GEOMETRY}"\ngnss_perod_s = 0.1\n[node]\nname = "x"\n',
        "obu_quoted": f'geometry_file = "{GEOMETRY}"\nseed = "3"\n[node]\nname = "x"\n',
        "warner_misspelt": '[node]\nname = "x"\n[warner]\nalgoritm = "rlrws"\n',
        "warner_quoted": '[node]\nname = "x"\n[staleness]\nspat_max_age_s = "1"\n',
        "recorder_misspelt": 'out = "r.mcap"\nrecord_clok = true\n[node]\nname = "x"\n',
        "recorder_quoted": 'out = "r.mcap"\n[node]\nname = "x"\nheartbeat_period_s = "1"\n',
        "not_toml": "a = [\n",
    }
    paths = {name: d / f"{name}.toml" for name in texts}
    for name, path in paths.items():
        path.write_text(texts[name], encoding="utf-8")
    return {**{name: str(p) for name, p in paths.items()}, "dir": str(d)}


MISTAKES: dict[str, tuple[Callable[[list[str]], int], list[tuple[list[str], str]]]] = {
    "rsu-sim": (
        rsu_main,
        [
            (["--config", "{dir}/none.toml"], "cannot read settings file"),
            (["--config", "{rsu_misspelt}"], "spat_perod_s: unknown key; did you mean"),
            (["--config", "{rsu_quoted}"], "spat_period_s: a number, not the string '0.1'"),
            (["--config", "{not_toml}"], "is not valid .toml"),
            (["--config", "{rsu_misspelt}", "--cnofig"], "did you mean '--config'?"),
        ],
    ),
    "obu-sim": (
        obu_main,
        [
            (["--config", "{dir}/none.toml"], "cannot read settings file"),
            (["--config", "{obu_misspelt}"], "did you mean 'gnss_period_s'?"),
            (["--config", "{obu_quoted}"], "seed: a number, not the string '3'"),
            (["--config", "{not_toml}"], "is not valid .toml"),
            (["--config", "{obu_quoted}", "--confgi", "x"], "did you mean '--config'?"),
        ],
    ),
    "rlrws-warner": (
        warner_main,
        [
            (["--config", "{dir}/none.toml"], "cannot read settings file"),
            (["--config", "{warner_misspelt}"], "did you mean 'algorithm'?"),
            (["--config", "{warner_quoted}"], "a number, not the string '1'"),
            (["--config", "{not_toml}"], "is not valid .toml"),
            (["--config", "{dir}"], "cannot read settings file"),
        ],
    ),
    "rlrws-record": (
        recorder_main,
        [
            (["--decode-from", "{dir}/none.mcap", "--out", "{dir}/o.mcap"], "cannot decode"),
            (["--config", "{recorder_misspelt}"], "did you mean 'record_clock'?"),
            (["--config", "{recorder_quoted}"], "a number, not the string '1'"),
            (["--config", "{not_toml}"], "is not valid .toml"),
            (["--run-id", "r", "--obsreve"], "did you mean '--observe'?"),
        ],
    ),
    "rlrws-j2735": (
        j2735_main,
        [
            (["decode", "--hex", "zz"], "--hex: not a hex string"),
            (["decde", "--hex", "00"], "did you mean 'decode'?"),
            (["decode", "{dir}/none.uper"], "cannot read"),
            (["encode", "{not_toml}"], "not JSON"),
            (["decode"], "one of the arguments --hex FILE is required"),
        ],
    ),
}


@pytest.mark.parametrize("prog", list(MISTAKES))
def test_five_typical_mistakes_get_one_line_and_exit_2(prog: str, tmp_path: Path) -> None:
    entry, mistakes = MISTAKES[prog]
    files = _configs(tmp_path)
    for argv, expected in mistakes:
        code, stderr = call(entry, [arg.format(**files) for arg in argv])
        assert_refused(code, stderr, prog)
        assert expected in stderr, (argv, stderr)
