"""Break points: bisect one factor for where a named acceptance check first fails.

Per scenario, warner, driver and value of each factor in `per`, the search runs the point at
`low` and at `high`, then halves the interval between the last value that passed and the
first that failed until it is at most `tolerance` wide. It assumes the check passes below a
threshold and fails above it; when `low` already fails or `high` still passes it says so
rather than guess. Every search point is a campaign point like the others (stored, resumable,
`phase = search`); the groups' points of a round run side by side.
"""

from __future__ import annotations

import itertools
import json
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from hil.campaign.design import factor_values
from hil.campaign.model import Campaign, CampaignError, Scalar
from hil.campaign.points import Point, make_point
from hil.scenarios.model import Scenario

RunPoints = Callable[[Sequence[Point], str], Mapping[str, Mapping[str, Any]]]


@dataclass
class Bracket:
    """One group's search: the values and points of the last pass and the first fail."""

    base: Scenario
    warner: str
    driver: str | None
    fixed: dict[str, Scalar]
    label: str
    low: float
    high: float
    last_pass: tuple[float, str] | None = None
    first_fail: tuple[float, str] | None = None
    note: str = ""

    @property
    def active(self) -> bool:
        return not self.note and self.last_pass is not None and self.first_fail is not None

    def row(self, factor: str, check: str) -> dict[str, Any]:
        return {
            "group": self.label,
            "factor": factor,
            "check": check,
            "last_pass": None if self.last_pass is None else self.last_pass[0],
            "last_pass_run": None if self.last_pass is None else self.last_pass[1],
            "first_fail": None if self.first_fail is None else self.first_fail[0],
            "first_fail_run": None if self.first_fail is None else self.first_fail[1],
            "note": self.note or "bracketed",
        }


def check_passed(row: Mapping[str, Any], check: str) -> bool | None:
    """Whether the row's acceptance check `check` passed; None when the run did not finish
    (an error row has no verdict)."""
    if row.get("status") not in ("passed", "failed"):
        return None
    checks = json.loads(str(row.get("acceptance.checks") or "[]"))
    for c in checks:
        if c["name"] == check:
            return bool(c["passed"])
    return None


def _groups(campaign: Campaign, bases: Sequence[Scenario]) -> list[Bracket]:
    search = campaign.search
    assert search is not None
    per_values = []
    for path in search.per:
        values = factor_values(campaign.factors[path])
        if values is None:
            raise CampaignError(f"search.per: {path!r} is a distribution, it needs values")
        per_values.append(values)
    out = []
    for base in bases:
        names = [c.name for c in base.acceptance]
        if search.check not in names:
            raise CampaignError(
                f"search.check {search.check!r}: scenario {base.name} has no such acceptance "
                f"check (it has: {', '.join(names) or 'none'})"
            )
        for warner, driver, combo in itertools.product(
            campaign.warners, campaign.drivers, itertools.product(*per_values)
        ):
            fixed = dict(zip(search.per, combo, strict=True))
            parts = [
                base.name,
                warner,
                driver or base.driver.name,
                *(f"{p}={v}" for p, v in fixed.items()),
            ]
            out.append(
                Bracket(base, warner, driver, fixed, " / ".join(parts), search.low, search.high)
            )
    return out


def _point(campaign: Campaign, b: Bracket, value: float, code: str) -> Point:
    search = campaign.search
    assert search is not None
    factors = {**b.fixed, search.factor: round(value, 9)}
    return make_point(
        b.base,
        b.warner,
        b.driver,
        factors,
        mode=campaign.mode,
        code=code,
        phase="search",
        extra={"search.group": b.label},
    )


def plan_search(campaign: Campaign, bases: Sequence[Scenario], code: str) -> list[Bracket]:
    """The search's groups, each with its low and high point validated (a bad factor path or
    value is a CampaignError before anything runs)."""
    groups = _groups(campaign, bases)
    for b in groups:
        _point(campaign, b, b.low, code)
        _point(campaign, b, b.high, code)
    return groups


def run_search(
    campaign: Campaign, groups: Sequence[Bracket], code: str, run: RunPoints
) -> list[dict[str, Any]]:
    """Bisect every group to the tolerance; the break-point table's rows."""
    search = campaign.search
    assert search is not None
    ends = {
        id(b): (_point(campaign, b, b.low, code), _point(campaign, b, b.high, code)) for b in groups
    }
    rows = run([p for pair in ends.values() for p in pair], "search: ends")
    for b in groups:
        lo, hi = ends[id(b)]
        at_low, at_high = (
            check_passed(rows[lo.point_id], search.check),
            check_passed(rows[hi.point_id], search.check),
        )
        if at_low is None or at_high is None:
            b.note = "a run at an end did not finish"
        elif not at_low:
            b.note = "fails already at low"
            b.first_fail = (b.low, lo.point_id)
        elif at_high:
            b.note = "passes still at high"
            b.last_pass = (b.high, hi.point_id)
        else:
            b.last_pass, b.first_fail = (b.low, lo.point_id), (b.high, hi.point_id)
    step = 0
    while True:
        active = [
            b
            for b in groups
            if b.active and b.first_fail[0] - b.last_pass[0] > search.tolerance  # type: ignore[index]
        ]
        if not active:
            break
        step += 1
        mids = {
            id(b): _point(campaign, b, (b.last_pass[0] + b.first_fail[0]) / 2, code) for b in active
        }  # type: ignore[index]
        rows = run(list(mids.values()), f"search: step {step}")
        for b in active:
            point = mids[id(b)]
            value = float(point.factors[search.factor])  # type: ignore[arg-type]
            verdict = check_passed(rows[point.point_id], search.check)
            if verdict is None:
                b.note = f"the run at {value} did not finish"
            elif verdict:
                b.last_pass = (value, point.point_id)
            else:
                b.first_fail = (value, point.point_id)
    return [b.row(search.factor, search.check) for b in groups]
