"""A campaign's JUnit file (`--junit FILE`, `hil.writeup.junit`): a case per stored row, named
by its scenario, case and factor values, with its wall time, seed and `repro` command; a
failure names the failed checks with their figures, an error (the run or its worker could not
end, a device under test that crashed or fell silent) gives the reason and its logs' tails,
and a point the campaign did not reach (it was interrupted) is skipped.
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from hil.writeup.junit import REPRO, JunitCase, JunitSuite, check_lines, error_detail, write_junit

NOT_RUN = "not run: the campaign was interrupted before this point; --resume runs it"


def case_name(row: Mapping[str, Any], factors: Sequence[str]) -> str:
    """`scenario: factor=value, ... (warner, driver driver, seed N)`; a search point's
    `search GROUP: factor=value, ...` (its group names scenario, warner and driver); the seed
    once, as a factor where it is one."""
    shown = [f for f in factors if row.get(f) is not None]
    values = ", ".join(f"{f}={row[f]}" for f in shown) or "base"
    seed = [] if "seed" in shown else [f"seed {row.get('seed')}"]
    if row.get("search.group"):
        return f"search {row['search.group']}: {values}" + (f" ({seed[0]})" if seed else "")
    who = ", ".join([str(row.get("warner")), f"{row.get('driver')} driver", *seed])
    return f"{row.get('scenario')}: {values} ({who})"


def _case(campaign: str, row: Mapping[str, Any], factors: Sequence[str]) -> JunitCase:
    head = (f"campaign.{campaign}.{row.get('scenario')}", case_name(row, factors))
    wall_s = row.get("wall_s") if isinstance(row.get("wall_s"), int | float) else None
    properties = {
        "seed": str(row.get("seed")),
        REPRO: str(row.get("repro")),
        "point": str(row.get("point_id")),
        "phase": str(row.get("phase")),
        "mode": str(row.get("mode")),
        "folder": str(row.get("run_dir")),
    }
    status = row.get("status")
    if status == "skipped":
        return JunitCase(*head, "skipped", None, NOT_RUN, properties=properties)
    if status == "error":
        reason = str(row.get("error") or "no reason given")
        detail = error_detail(Path(str(row.get("run_dir"))), reason)
        return JunitCase(*head, "error", wall_s, reason, detail, properties)
    if status == "failed":
        failed = check_lines(json.loads(str(row.get("acceptance.checks") or "[]")))
        message = "acceptance failed: " + ("; ".join(failed) or "no checks stored")
        return JunitCase(*head, "failed", wall_s, message, "\n".join(failed), properties)
    return JunitCase(*head, "passed", wall_s, properties=properties)


def write_campaign_junit(
    path: Path,
    campaign: str,
    rows: Sequence[Mapping[str, Any]],
    factors: Sequence[str],
    not_run: Sequence[Mapping[str, Any]] = (),
) -> Path:
    """One suite named for the campaign: a case per row, then one per point `not_run` (the
    columns every row has, `hil.campaign.runner.base_row`), skipped."""
    cases = [_case(campaign, r, factors) for r in rows]
    cases += [_case(campaign, {**r, "status": "skipped"}, factors) for r in not_run]
    return write_junit(path, f"campaign {campaign}", [JunitSuite(campaign, cases)])
