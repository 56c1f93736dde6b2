"""`rlrws-hil accept`: an acceptance plan run against a warner, its tamper-evident report."""

from __future__ import annotations

import argparse
import hashlib
import shutil
from pathlib import Path
from typing import TYPE_CHECKING

from rich.console import Console

from hil.cli.arguments import CliError, add_dut_arguments, dut_kwargs
from hil.suite.matrix import RunFn
from hil.writeup.run_folder import say_unfinished, unfinished_runs
from rlrws.core.registry import warner_names

if TYPE_CHECKING:
    from hil.cli.arguments import Subcommands


def add_parser(sub: Subcommands) -> None:
    accept = sub.add_parser(
        "accept",
        help="run an acceptance plan and write a tamper-evident report",
        description="Run every requirement of PLAN against a warner and write report.html, "
        "report.json, junit.xml and manifest.sha256 (docs/acceptance.md). Exit 0 only if "
        "every requirement passes.",
    )
    accept.add_argument("plan", metavar="PLAN", help="a built-in plan (paper, pre-field) or a file")
    accept.add_argument("--warner", choices=warner_names(), help="default: each scenario's")
    add_dut_arguments(accept)
    accept.add_argument("--out", type=Path, required=True, help="output folder")
    accept.set_defaults(handler=handle)


def handle(args: argparse.Namespace, run_fn: RunFn | None, console: Console) -> int:
    from hil.acceptance.plan import PlanError
    from hil.acceptance.runs import RUNS_DIR, run_plan

    dut = dut_kwargs(args)
    _drop_unfinished(console, args.out, args.out / RUNS_DIR)
    try:
        body = run_plan(
            args.plan,
            args.out,
            warner=args.warner,
            warner_cmd=dut.get("warner_cmd"),
            dut_timeout_s=dut.get("dut_timeout_s"),
            run_fn=run_fn,
        )
    except (PlanError, ValueError) as exc:
        raise CliError(str(exc), 2) from None
    for req in body["requirements"]:
        mark = "[green]PASS[/]" if req["passed"] else "[red]FAIL[/]"
        console.print(f"{mark} {req['id']}: {req['text']}")
    verdict = "[green]accepted[/]" if body["passed"] else "[red]not accepted[/]"
    manifest = args.out / "manifest.sha256"
    digest = hashlib.sha256(manifest.read_bytes()).hexdigest()
    console.print(f"{verdict}: report in {args.out / 'report.html'}")
    console.print(f"sha256 of {manifest}: {digest} (keep it apart from the folder)")
    return 0 if body["passed"] else 1


def _drop_unfinished(console: Console, out: Path, runs: Path) -> None:
    """Remove the unfinished runs among the plan's run folders (`runs`): a killed run is no
    evidence, and the plan runs its scenarios anew; say so, and of those elsewhere in `out`
    that they are left as they are."""
    found = unfinished_runs(out)
    ours = {f for f in found if f.parent == runs}
    say_unfinished(
        console,
        found,
        lambda f: (
            "removed, no evidence (the plan's runs are run anew)"
            if f in ours
            else "not a run folder of accept's, left as it is"
        ),
    )
    for folder in ours:
        shutil.rmtree(folder)
