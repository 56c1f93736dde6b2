"""`rlrws-hil`'s entry point: the parser each command module adds itself to, the exit code of
a command's error and of an interrupt, the console script. What the commands do and their
exit codes: `hil.cli`."""

from __future__ import annotations

import argparse
import gc
import signal
import sys
import threading
from collections.abc import Sequence
from typing import NoReturn

from rich.console import Console

from hil.cli import accept, bench, campaign, field_import, replay, run, suite
from hil.cli.arguments import CliError
from hil.suite.matrix import RunFn, wide_console
from rlrws.bus.process_exit import exit_after
from rlrws.common.input_errors import OneLineParser

COMMANDS = (run, suite, campaign, replay, accept, field_import, bench)
"""The command modules, in the help's order: each has `add_parser(sub)`, which adds its
subcommand with `handler(args, run_fn, console) -> exit code` as its default."""


def build_parser() -> argparse.ArgumentParser:
    parser = OneLineParser(
        prog="rlrws-hil",
        description="Hardware-in-the-loop rig for the red light running warning system.",
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for command in COMMANDS:
        command.add_parser(sub)
    return parser


def _interrupt(_signum: int, _frame: object) -> None:
    raise KeyboardInterrupt


def main(
    argv: Sequence[str] | None = None,
    *,
    run_fn: RunFn | None = None,
    console: Console | None = None,
) -> int:
    args = build_parser().parse_args(argv)
    console = console or wide_console()
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGTERM, _interrupt)  # stop a run's processes, as Ctrl-C does
    try:
        return int(args.handler(args, run_fn, console))
    except CliError as exc:
        print(f"rlrws-hil: error: {exc}", file=sys.stderr)
        return exc.code
    except KeyboardInterrupt:
        print("rlrws-hil: interrupted", file=sys.stderr)
        return 130


def cli() -> NoReturn:
    """The `rlrws-hil` console script: `main` with everything imported frozen out of the cyclic
    GC (a full collection walks the rig's 100,000 objects in 0.18 s, once a run) and a quick
    exit (`rlrws.bus.process_exit`)."""
    gc.freeze()
    exit_after(main)


if __name__ == "__main__":
    cli()
