"""Command line of a process: `--config FILE` (TOML or JSON) into one pydantic settings model.

Shared by the warner and the simulators so that every process fails the same way on a bad
config: a message naming the file and the bad key, exit code 2, no traceback. Reading and
validating the file is the bus's `load_settings_file`.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from typing import TypeVar

from pydantic import BaseModel

from rlrws.bus.config import SettingsFileError, load_settings_file

M = TypeVar("M", bound=BaseModel)

EXIT_CONFIG = 2


def settings_from_argv(
    argv: Sequence[str] | None, model: type[M], prog: str, description: str
) -> M:
    """Parse `--config FILE` and load it; on any error print it and exit with code 2."""
    parser = argparse.ArgumentParser(prog=prog, description=description)
    parser.add_argument(
        "--config", required=True, metavar="FILE", help="settings file (.toml or .json)"
    )
    args = parser.parse_args(argv)
    try:
        return load_settings_file(model, args.config)
    except SettingsFileError as exc:
        print(f"{prog}: {exc}", file=sys.stderr)
        raise SystemExit(EXIT_CONFIG) from None
