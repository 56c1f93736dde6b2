"""The `main` of a bus process: `--config FILE` (TOML or JSON) into one pydantic settings
model, logging, the process's node built and run until it is stopped.

Shared by the warner and the simulators so that every process fails the same way on a bad
config or an unreachable bus: a message naming the file and the bad key (or the endpoint),
exit code 2, no traceback. Reading and validating the file is the bus's `load_settings_file`.
"""

from __future__ import annotations

import gc
import logging
import sys
from collections.abc import Callable, Sequence
from typing import TypeVar

from pydantic import BaseModel

from rlrws.bus.config import SettingsFileError, load_settings_file
from rlrws.bus.node import NameInUseError, Node
from rlrws.common.input_errors import OneLineParser

M = TypeVar("M", bound=BaseModel)

EXIT_CONFIG = 2


def settings_from_argv(
    argv: Sequence[str] | None, model: type[M], prog: str, description: str
) -> M:
    """Parse `--config FILE` and load it; on any error print it and exit with code 2."""
    parser = OneLineParser(prog=prog, description=description)
    parser.add_argument(
        "--config", required=True, metavar="FILE", help="settings file (.toml or .json)"
    )
    args = parser.parse_args(argv)
    try:
        return load_settings_file(model, args.config)
    except SettingsFileError as exc:
        print(f"{prog}: {exc}", file=sys.stderr)
        raise SystemExit(EXIT_CONFIG) from None


def process_main(
    argv: Sequence[str] | None,
    model: type[M],
    prog: str,
    description: str,
    build: Callable[[M], tuple[Node, Callable[[], int | None]]],
    build_errors: tuple[type[Exception], ...],
    describe: Callable[[M], str] | None = None,
) -> int:
    """The whole `main` of a bus process: settings, logging, `build` (the node, wired, and
    what to close after it, which may return an exit code), run until SIGTERM/SIGINT or the
    node is stopped. A `build_errors` exception (a bad geometry file, a bus that cannot be
    reached), or a node name the run has already (`NameInUseError`), exits 2 with its
    message."""
    settings = settings_from_argv(argv, model, prog, description)
    logging.basicConfig(level=logging.INFO, format=f"%(asctime)s {prog} %(levelname)s %(message)s")
    try:
        node, close = build(settings)
    except build_errors as exc:
        print(f"{prog}: {exc}", file=sys.stderr)
        return EXIT_CONFIG
    if describe is not None:
        logging.getLogger(prog).info(describe(settings))
    # What exists now (modules, settings, the node) lives as long as the process. Frozen, the
    # cyclic GC stops walking it in every full collection: the warner holds about 180,000
    # such objects, which would make its full collections during a run 0.12 s instead of 0.04 s.
    gc.freeze()
    refused = False
    try:
        node.run()
    except NameInUseError as exc:  # a second process of one name: it never started
        print(f"{prog}: {exc}", file=sys.stderr)
        refused = True
    finally:
        code = close()
    return EXIT_CONFIG if refused else code or 0


def nothing_to_close() -> None:
    """For `process_main`: a process whose node is all it has to close."""
