"""A command line run in the test's process, and the project's error style asserted on it:
exit 2, one line `PROG: error: ...` on stderr, no traceback."""

from __future__ import annotations

import contextlib
import io
import re
from collections.abc import Callable, Sequence
from typing import Any

from hil.cli.main import main


class Loaded(BaseException):
    """The command got past loading its input: the run would start (not an error)."""


def _reach_run(*_args: Any, **_kwargs: Any) -> Any:
    raise Loaded


def call(entry: Callable[[list[str]], int], argv: Sequence[str]) -> tuple[int | None, str]:
    """`entry(argv)` (a console script's `main`) in this process: its exit code (also from
    SystemExit, as argparse exits) and its stderr; None if it reached a run (`Loaded`). Any
    other exception fails the test."""
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        try:
            code: int | None = entry(list(argv))
        except Loaded:
            code = None
        except SystemExit as exc:
            code = exc.code if isinstance(exc.code, int) else 1
    return code, err.getvalue()


def cli(argv: Sequence[str]) -> tuple[int | None, str]:
    """`rlrws-hil ARGV` in this process (`call`), its runs stopped before they start."""
    return call(lambda args: main(args, run_fn=_reach_run), argv)


def assert_refused(code: int | None, stderr: str, prog: str = "rlrws-hil") -> None:
    """Exit 2 with the CLI's error: one line `PROG[ COMMAND]: [error: ]WHAT`, no traceback."""
    assert "Traceback" not in stderr
    assert code == 2, stderr
    lines = stderr.rstrip("\n").split("\n")
    assert len(lines) == 1, stderr
    said = re.match(rf"{re.escape(prog)}( [a-z-]+)?: (error: )?(.{{8,}})$", lines[0])
    assert said, stderr
