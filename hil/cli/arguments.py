"""What the commands share: the error they report, the argument types, the arguments of a
command as the device under test, a scenario's loading and the rig's `run_scenario`, cold for
one run and warm for many."""

from __future__ import annotations

import argparse
import math
import os
from datetime import datetime
from pathlib import Path
from typing import TYPE_CHECKING, Any

from hil.run.dut_command import DEFAULT_DUT_TIMEOUT_S
from hil.scenarios.loader import ScenarioError, load_scenario
from hil.scenarios.model import check_seed
from hil.suite.matrix import RunFn

if TYPE_CHECKING:
    from hil.campaign.warm_runs import WarmRuns

    Subcommands = argparse._SubParsersAction[argparse.ArgumentParser]
    """What each command module's `add_parser(sub)` adds its parser to."""

MODES = ("lockstep", "realtime")


class CliError(Exception):
    """A failure to report on stderr with an exit code (2: bad input, 1: failed run)."""

    def __init__(self, message: str, code: int) -> None:
        super().__init__(message)
        self.code = code


def parse_seed(text: str) -> int:
    """argparse type of `--seed`: an integer SUMO and NumPy both take (`check_seed`)."""
    try:
        seed = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None
    try:
        return check_seed(seed)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def parse_positive_s(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"must be a positive number of seconds: {text!r}")
    return value


def parse_utc(text: str) -> datetime:
    try:
        value = datetime.fromisoformat(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not an ISO 8601 time: {text!r}") from None
    if value.utcoffset() is None:
        raise argparse.ArgumentTypeError(f"give the time zone (e.g. Z): {text!r}")
    return value


def parse_out_dir(text: str) -> Path:
    """argparse type of a command's `--out` folder: a folder, or a path that can become one
    (its nearest existing parent is a folder this user may write). Checked before anything
    runs, so that a suite or a campaign does not fail on its output after its runs."""
    path = Path(text)
    if path.exists() and not path.is_dir():
        raise argparse.ArgumentTypeError(f"{text} is a file, not a folder")
    parent = path if path.exists() else next(p for p in path.absolute().parents if p.exists())
    if not parent.is_dir():
        raise argparse.ArgumentTypeError(f"{text}: {parent} is a file, not a folder")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise argparse.ArgumentTypeError(f"{text}: {parent} is not writable")
    return path


def parse_out_file(text: str) -> Path:
    """argparse type of an output file (`--json F`, `--out F.mcap`): not a folder, and its
    folder can be made (`parse_out_dir`)."""
    path = Path(text)
    if path.is_dir():
        raise argparse.ArgumentTypeError(f"{text} is a folder, not a file")
    parse_out_dir(str(path.parent))
    return path


def add_dut_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--warner-cmd",
        metavar='"CMD ARGS"',
        help="run this command as the warner under test instead of a registered warner "
        "(its bus connection, run id and clock come in RLRWS_* environment variables, "
        "docs/protocol.md)",
    )
    parser.add_argument(
        "--dut-timeout",
        type=parse_positive_s,
        default=DEFAULT_DUT_TIMEOUT_S,
        metavar="S",
        help="with --warner-cmd: the run fails once the command is silent this long "
        "(not alive, a grant not acked, realtime: no warning; default %(default)s)",
    )


def dut_kwargs(args: argparse.Namespace) -> dict[str, Any]:
    """`run_scenario`'s keywords for a command as the device under test (none without)."""
    if args.warner_cmd is None:
        return {}
    if args.warner is not None:
        raise CliError("--warner and --warner-cmd exclude each other", 2)
    return {"warner_cmd": args.warner_cmd, "dut_timeout_s": args.dut_timeout}


def load(name_or_path: str) -> Any:
    try:
        return load_scenario(name_or_path)
    except ScenarioError as exc:
        raise CliError(str(exc), 2) from None


def rig_run_fn() -> RunFn:
    try:
        from hil.run.rig import run_scenario
    except ImportError as exc:
        raise CliError(f"the rig (hil.run.rig.run_scenario) cannot be imported: {exc}", 1) from None
    return run_scenario


def warm_runs() -> WarmRuns:
    """A `run_fn` for many runs in a row, each started warm (`hil.campaign.warm_runs`); a
    context manager that ends its fork server."""
    try:
        from hil.campaign.warm_runs import WarmRuns
    except ImportError as exc:
        raise CliError(f"the rig (hil.campaign.warm_runs) cannot be imported: {exc}", 1) from None
    return WarmRuns()
