"""Command line and TOML config of a process: `--config FILE` into one pydantic model.

Shared by the warner and the simulators so that every process fails the same way on a bad
config: a message naming the file and the bad key, exit code 2, no traceback.
"""

from __future__ import annotations

import argparse
import sys
import tomllib
from collections.abc import Sequence
from pathlib import Path
from typing import TypeVar

from pydantic import BaseModel, ValidationError

M = TypeVar("M", bound=BaseModel)


class ConfigError(Exception):
    """The config file is missing, not TOML, or does not fit the settings model."""


def _describe(exc: ValidationError) -> str:
    lines = []
    for err in exc.errors():
        where = ".".join(str(p) for p in err["loc"]) or "(top level)"
        lines.append(f"  {where}: {err['msg']}")
    return "\n".join(lines)


def load_settings(path: Path, model: type[M]) -> M:
    """Read a TOML file into `model`; every problem is a ConfigError naming file and key."""
    try:
        raw = tomllib.loads(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise ConfigError(f"{path}: cannot read config: {exc.strerror or exc}") from exc
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{path}: not valid TOML: {exc}") from exc
    try:
        return model.model_validate(raw)
    except ValidationError as exc:
        raise ConfigError(f"{path}: invalid config\n{_describe(exc)}") from exc


def settings_from_argv(
    argv: Sequence[str] | None, model: type[M], prog: str, description: str
) -> M:
    """Parse `--config FILE` and load it; on any error print it and exit with code 2."""
    parser = argparse.ArgumentParser(prog=prog, description=description)
    parser.add_argument(
        "--config", type=Path, required=True, metavar="FILE", help="TOML settings file"
    )
    args = parser.parse_args(argv)
    try:
        return load_settings(args.config, model)
    except ConfigError as exc:
        print(f"{prog}: {exc}", file=sys.stderr)
        raise SystemExit(2) from None
