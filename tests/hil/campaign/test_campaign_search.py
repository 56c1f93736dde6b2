"""The break-point search bisects to the tolerance and names the last pass and first fail."""

from __future__ import annotations

import json
import tomllib
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import pytest

from hil.campaign.model import CampaignError, campaign_from_dict
from hil.campaign.points import Point, load_bases
from hil.campaign.search import check_passed, plan_search, run_search

CHECK = "no red light violation"


def _campaign(extra: str = "") -> Any:
    text = f"""
name = "s"
scenarios = ["single-red", "single-green-to-red"]
[factors]
"link.latency_s" = [0.15]
[search]
factor = "link.latency_s"
check = "{CHECK}"
low = 0.0
high = 4.0
tolerance = 0.05
{extra}
"""
    return campaign_from_dict(tomllib.loads(text), "s.toml")


def _fake(thresholds: Mapping[str, float], calls: list[int]) -> Any:
    """A run that fails the check above the scenario's threshold latency."""

    def run(points: Sequence[Point], _description: str) -> dict[str, dict[str, Any]]:
        calls.append(len(points))
        out = {}
        for p in points:
            ok = p.factors["link.latency_s"] <= thresholds[p.scenario]  # type: ignore[operator]
            checks = [{"name": CHECK, "passed": ok}]
            out[p.point_id] = {
                "status": "passed" if ok else "failed",
                "acceptance.checks": json.dumps(checks),
            }
        return out

    return run


def test_bisection_brackets_each_scenarios_threshold_to_the_tolerance() -> None:
    campaign = _campaign()
    bases = load_bases(campaign, Path("s.toml"))
    groups = plan_search(campaign, bases, "src-x")
    calls: list[int] = []
    table = run_search(
        campaign, groups, "src-x", _fake({"single-red": 1.3, "single-green-to-red": 0.71}, calls)
    )
    by_group = {r["group"].split(" / ")[0]: r for r in table}
    for name, threshold in (("single-red", 1.3), ("single-green-to-red", 0.71)):
        row = by_group[name]
        assert row["last_pass"] <= threshold < row["first_fail"]
        assert row["first_fail"] - row["last_pass"] <= 0.05
        assert row["note"] == "bracketed" and row["last_pass_run"] != row["first_fail_run"]
    assert calls[0] == 4 and all(n == 2 for n in calls[1:])  # both groups in every round


def test_an_unbracketed_search_says_so() -> None:
    campaign = _campaign()
    groups = plan_search(campaign, load_bases(campaign, Path("s.toml")), "src-x")
    table = run_search(
        campaign, groups, "src-x", _fake({"single-red": 9.0, "single-green-to-red": -1.0}, [])
    )
    notes = {r["group"].split(" / ")[0]: r["note"] for r in table}
    assert notes == {
        "single-red": "passes still at high",
        "single-green-to-red": "fails already at low",
    }


def test_a_check_the_scenario_does_not_have_is_an_error_before_any_run() -> None:
    campaign = _campaign().model_copy(
        update={"search": _campaign().search.model_copy(update={"check": "nope"})}
    )
    with pytest.raises(CampaignError, match="search.check 'nope': scenario single-red has no such"):
        plan_search(campaign, load_bases(campaign, Path("s.toml")), "src-x")


def test_check_passed_reads_the_row() -> None:
    row = {"status": "failed", "acceptance.checks": json.dumps([{"name": CHECK, "passed": False}])}
    assert check_passed(row, CHECK) is False
    assert check_passed({"status": "error"}, CHECK) is None
