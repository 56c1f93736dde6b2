"""`rlrws-hil suite`: every built-in scenario with the proposed warner, the baseline and the
SUMO default, judged against the paper's targets and written up."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING

from rich.console import Console

from hil.cli.arguments import MODES, load, parse_out_dir, parse_out_file, parse_seed, warm_runs
from hil.scenarios.loader import BUILTIN_SCENARIOS
from hil.suite.matrix import PROPOSED, RunFn, plan_suite, run_matrix, with_proposed
from hil.writeup.run_folder import say_unfinished, unfinished_runs
from rlrws.core.registry import warner_names

if TYPE_CHECKING:
    from hil.cli.arguments import Subcommands


def add_parser(sub: Subcommands) -> None:
    suite = sub.add_parser(
        "suite",
        help="every built-in scenario with the proposed warner, the baseline, the SUMO default",
        description="Run the suite and write report.md, suite.json, figures and JUnit XML.",
    )
    suite.add_argument("--out", type=parse_out_dir, default=Path("out/suite"))
    suite.add_argument("--junit", type=parse_out_file, help="write JUnit XML here")
    suite.add_argument("--mode", choices=MODES, default="lockstep")
    suite.add_argument("--seed", type=parse_seed, help="default: each scenario's seed")
    suite.add_argument(
        "--warner",
        choices=warner_names(),
        default=PROPOSED.warner,
        help="the registered warner in the proposed warner's columns (default: %(default)s)",
    )
    suite.add_argument(
        "--scenario", action="append", metavar="NAME", help="only these (repeatable)"
    )
    suite.set_defaults(handler=handle)


def handle(args: argparse.Namespace, run_fn: RunFn | None, console: Console) -> int:
    """The suite, its runs started warm (`hil.campaign.warm_runs`) unless `run_fn` is given."""
    if run_fn is not None:
        return _suite(args, run_fn, console)
    with warm_runs() as warm:
        return _suite(args, warm, console)


def _suite(args: argparse.Namespace, run_fn: RunFn, console: Console) -> int:
    scenarios = [load(name) for name in (args.scenario or BUILTIN_SCENARIOS)]
    variants, extra = with_proposed(args.warner)
    planned = {
        spec.out_dir
        for spec in plan_suite(
            [s.name for s in scenarios], args.out, variants=variants, extra=extra
        )
    }
    say_unfinished(
        console,
        unfinished_runs(args.out),
        lambda f: "run again" if f in planned else "not a run of this suite, left as it is",
    )
    outcomes = run_matrix(
        scenarios,
        run_fn,
        args.out,
        mode=args.mode,
        seed=args.seed,
        variants=variants,
        extra=extra,
        console=console,
    )
    from hil.writeup.suite_report import finish_suite  # the figures: once the runs are done

    result = finish_suite(outcomes, args.out, junit_path=args.junit, console=console)
    console.print(f"report: {result.report_path}")
    return 0 if result.passed else 1
