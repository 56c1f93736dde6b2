"""The campaign file: the minimal form loads, and every wrong key or value is named."""

from __future__ import annotations

import tomllib
from pathlib import Path

import pytest

from hil.campaign.model import (
    CampaignError,
    Distribution,
    Range,
    builtin_campaigns,
    campaign_from_dict,
    load_campaign,
)

MINIMAL = """
name = "latency-sweep"
scenarios = ["single-red"]
warners = ["rlrws"]
design = "grid"
[factors]
"link.latency_s" = [0.15, 0.6]
seed = [1, 2]
"""


def _load(text: str) -> object:
    return campaign_from_dict(tomllib.loads(text), "c.toml")


def test_the_minimal_form_of_the_issue_loads() -> None:
    c = _load(MINIMAL)
    assert c.design.kind == "grid"
    assert c.factors == {"link.latency_s": [0.15, 0.6], "seed": [1, 2]}
    assert c.drivers == [None] and c.warners == ["rlrws"]


def test_a_range_includes_its_stop_and_a_distribution_is_a_table() -> None:
    c = _load(
        'name = "x"\nscenarios = ["single-red"]\ndesign = { kind = "lhs", count = 5, seed = 3 }\n'
        '[factors]\n"link.latency_s" = { start = 0.1, stop = 0.5, step = 0.2 }\n'
        '"driver.params.delay_s" = { distribution = "uniform", low = 0.5, high = 2.0 }\n'
    )
    latency = c.factors["link.latency_s"]
    assert isinstance(latency, Range) and latency.values() == [0.1, 0.3, 0.5]
    assert isinstance(c.factors["driver.params.delay_s"], Distribution)
    assert c.design.count == 5 and c.design.seed == 3


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ('colour = "red"\n' + MINIMAL, "colour: unknown key"),
        (MINIMAL + '"x.y" = 1\n', "factor 'x.y': a list of values, a range"),
        (MINIMAL + '"x.y" = { start = 0, stop = 1 }\n', "factor 'x.y': step: Field required"),
        (MINIMAL.replace('"grid"', '"sobol"'), "design.kind"),
        (MINIMAL.replace('design = "grid"', 'design = "lhs"'), "a lhs design needs a count"),
        (MINIMAL.replace('["rlrws"]', '["nobody"]'), "nobody"),
        (MINIMAL + '"bad path!" = [1]\n', "'bad path!' is not a dotted path"),
        (MINIMAL + '"x.y" = { start = 1, stop = 0, step = 1 }\n', "stop 0.0 is below start 1.0"),
        (MINIMAL + '"x.y" = { distribution = "uniform", low = 1, high = 2 }\n', "a grid needs"),
        (MINIMAL + '"x.y" = []\n', "factor 'x.y': values: List should have at least 1 item"),
        (MINIMAL.replace("0.6]", "nan]"), "finite"),
        (
            MINIMAL + '[search]\nfactor = "seed"\ncheck = "c"\nlow = 2\nhigh = 1\ntolerance = 1\n',
            "high 1.0 is not above low 2.0",
        ),
    ],
)
def test_a_wrong_campaign_is_one_clear_error(text: str, message: str) -> None:
    with pytest.raises(CampaignError) as exc:
        _load(text)
    assert message in str(exc.value) and "c.toml" in str(exc.value)
    assert "\n" not in str(exc.value)


def test_files_and_builtins_load_and_a_missing_file_is_named(tmp_path: Path) -> None:
    assert {"smoke", "paper-latency"} <= set(builtin_campaigns())
    path = tmp_path / "c.toml"
    path.write_text(MINIMAL)
    assert load_campaign(path)[0].name == "latency-sweep"
    with pytest.raises(CampaignError, match="not valid TOML"):
        path.write_text("name = ")
        load_campaign(path)
    with pytest.raises(CampaignError, match="campaign file not found: .*nope.toml"):
        load_campaign(tmp_path / "nope.toml")


@pytest.mark.parametrize(
    ("text", "message"),
    [
        (MINIMAL.replace('"link.latency_s"', '"link.latency"'), "link.latency: unknown key"),
        (MINIMAL.replace('"single-red"', '"no-such"'), "scenario 'no-such': unknown scenario"),
        (MINIMAL.replace("name =", "nam ="), "name: Field required"),
    ],
)
def test_the_cli_refuses_a_bad_campaign_before_anything_runs(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], text: str, message: str
) -> None:
    from hil.cli import main as cli

    path = tmp_path / "c.toml"
    path.write_text(text)
    out = tmp_path / "out"
    assert cli.main(["campaign", str(path), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("rlrws-hil: error: ") and message in err and err.count("\n") == 1
    assert not out.exists() or not list((out / "runs").glob("*"))


CASES = """
[[cases]]
name = "frozen"
set = { faults = [{ kind = "spat-frozen", start_s = 15.0, duration_s = 5.0 }] }

[[cases]]
name = "late"
set = { "link.latency_s" = 0.6 }
"""


def test_cases_are_named_tables_of_paths() -> None:
    c = _load(MINIMAL.replace("[factors]", CASES + "[factors]"))
    assert [k.name for k in c.cases] == ["frozen", "late"]
    assert c.cases[0].set["faults"][0]["kind"] == "spat-frozen"
    assert c.cases[1].set == {"link.latency_s": 0.6}


@pytest.mark.parametrize(
    ("cases", "message"),
    [
        (CASES.replace('"late"', '"frozen"'), "the name 'frozen' is given twice"),
        (CASES.replace('"link.latency_s"', '"link latency"'), "'link latency' is not a dotted"),
        (CASES.replace('name = "late"\n', ""), "cases.1.name: Field required"),
        (CASES.replace("set =", "sett ="), "cases[frozen].sett: unknown key; did you mean 'set'?"),
        (
            CASES
            + '[search]\nfactor = "link.latency_s"\ncheck = "c"\nlow = 0\nhigh = 1\n'
            + "tolerance = 1\n",
            "a campaign with cases takes no [search]",
        ),
    ],
)
def test_a_wrong_case_is_one_clear_error(cases: str, message: str) -> None:
    text = MINIMAL.replace("[factors]", cases.split("[search]")[0] + "[factors]")
    if "[search]" in cases:
        text += "[search]" + cases.split("[search]")[1]
    with pytest.raises(CampaignError) as exc:
        _load(text)
    assert message in str(exc.value) and "\n" not in str(exc.value)
