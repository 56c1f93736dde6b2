"""`rlrws-hil campaign`: a sweep of scenarios and factors on a dask cluster."""

from __future__ import annotations

import argparse
import importlib
from typing import TYPE_CHECKING

from rich.console import Console

from hil.cli.arguments import CliError, parse_out_dir, parse_out_file
from hil.suite.matrix import RunFn

if TYPE_CHECKING:
    from hil.cli.arguments import Subcommands

CAMPAIGN_MODULE = "hil.campaign.campaign"
"""`rlrws-hil campaign`'s module: hil.campaign sits above the rest of hil (its workers run the
rig), so the CLI looks it up by name when the command runs, as it does the benches."""


def add_parser(sub: Subcommands) -> None:
    campaign = sub.add_parser(
        "campaign",
        help="a campaign: a sweep of scenarios and factors on a dask cluster (docs/campaigns.md)",
        description="Run a campaign file; write results.parquet, report.html and report.md.",
    )
    campaign.add_argument(
        "file", metavar="FILE_OR_NAME", help="a campaign .toml file or a built-in name"
    )
    campaign.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="a running dask scheduler, e.g. tcp://127.0.0.1:8786 (default: a LocalCluster)",
    )
    campaign.add_argument(
        "--workers", type=int, help="workers of the embedded cluster (default: one per CPU)"
    )
    campaign.add_argument(
        "--out", type=parse_out_dir, help="campaign folder (default out/campaigns/<name>)"
    )
    campaign.add_argument(
        "--resume", action="store_true", help="keep the folder's finished points and run the rest"
    )
    campaign.add_argument(
        "--junit", type=parse_out_file, help="write JUnit XML here (one testcase per run)"
    )
    campaign.set_defaults(handler=handle)


def handle(args: argparse.Namespace, _run_fn: RunFn | None, console: Console) -> int:
    campaign = importlib.import_module(CAMPAIGN_MODULE)
    try:
        result = campaign.run_campaign(
            args.file,
            args.out,
            scheduler=args.scheduler,
            workers=args.workers,
            resume=args.resume,
            junit=args.junit,
            console=console,
        )
    except campaign.CampaignError as exc:
        raise CliError(str(exc), 2) from None
    console.print(f"results: {result.out_dir / 'results.parquet'}; report: {result.report}")
    if result.interrupted:
        return 130
    return 1 if result.errors else 0
