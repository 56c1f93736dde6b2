"""`rlrws-hil replay`: a recording's warner inputs fed to a warner, its warnings compared."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING

from rich.console import Console

from hil.cli.arguments import MODES, CliError, add_dut_arguments, parse_out_dir
from hil.run.zygote import run_launcher
from hil.suite.matrix import RunFn
from hil.suite.progress import step_progress
from rlrws.core.registry import warner_names

if TYPE_CHECKING:
    from hil.cli.arguments import Subcommands


def add_parser(sub: Subcommands) -> None:
    replay = sub.add_parser(
        "replay",
        help="feed a recording's warner inputs to a warner and compare its warnings",
        description="Replay RECORDING.mcap's obu/v2x, obu/gnss and can/* into a warner at "
        "their recorded times and write replay.json, replay_diff.csv and replay.png.",
    )
    replay.add_argument("recording", type=Path, metavar="RECORDING.mcap")
    replay.add_argument(
        "--warner",
        choices=warner_names(),
        help="default: the recording's own warner settings (its run folder's config), else rlrws",
    )
    add_dut_arguments(replay)
    replay.add_argument(
        "--warner-setting",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="a setting of the warner process (dotted, TOML value), e.g. "
        "spat_timing.lag_bound_s=1.2 or staleness.spat_clock_tolerance_s=0.4; repeatable",
    )
    replay.add_argument("--mode", choices=MODES, default="lockstep")
    replay.add_argument(
        "--out", type=parse_out_dir, help="output folder (default: beside the recording)"
    )
    replay.set_defaults(handler=handle)


def handle(args: argparse.Namespace, _run_fn: RunFn | None, console: Console) -> int:
    from hil.recordings.warner_replay import RecordingError, ReplayError, replay, warner_setting

    if args.warner_cmd is not None and args.warner is not None:
        raise CliError("--warner and --warner-cmd exclude each other", 2)
    out_dir = args.out or args.recording.parent / "replay"
    try:
        warner_app = warner_setting(args.warner_setting)
    except ValueError as exc:
        raise CliError(str(exc), 2) from None
    try:
        with run_launcher() as launcher, step_progress(console, "recorded s") as progress:
            body = replay(
                args.recording,
                out_dir,
                warner=args.warner,
                warner_cmd=args.warner_cmd,
                mode=args.mode,
                dut_timeout_s=args.dut_timeout,
                warner_app=warner_app,
                progress=progress,
                launcher=launcher,
            )
    except RecordingError as exc:
        raise CliError(str(exc), 2) from None
    except ReplayError as exc:
        raise CliError(str(exc), 1) from None
    except ValueError as exc:
        raise CliError(str(exc), 2) from None
    console.print(
        f"{body['decisions']} decisions matched of {body['recorded_decisions']} recorded, "
        f"{body['replayed_decisions']} replayed; max |du| {body['max_abs_du']}, colour "
        f"agreement {body['color_agreement']}, first warning shift "
        f"{body['first_warning_shift_s']} s; files in {out_dir}"
    )
    return 0
