"""How a bus process leaves once its node is closed: without the interpreter's teardown.

Every process of a run (the warner, the simulators, the recorder) closes its Zenoh session,
its files and its CAN port itself before `main` returns. What Python would do after that is
free every module object: for the warner (scipy.stats, numba, casadi) that takes 0.2-0.3 s of
CPU, and the rig waits for it at the end of every run. So the console scripts run `main`,
then the exit handlers, flush what is buffered, and end the process with `os._exit`.

`main` itself still returns its exit code, so tests and other callers in the same interpreter
are not affected. An uncaught exception is left to Python (traceback, code 1, full teardown).
"""

from __future__ import annotations

import atexit
import contextlib
import logging
import os
import sys
from collections.abc import Callable
from typing import NoReturn


def exit_code(exc: SystemExit) -> int:
    """The process exit code Python would use for `exc` (a message is printed to stderr)."""
    if exc.code is None:
        return 0
    if isinstance(exc.code, int):
        return exc.code
    print(exc.code, file=sys.stderr)
    return 1


def exit_after(main: Callable[[], int]) -> NoReturn:
    """Run `main` and end the process with its code, skipping the module teardown."""
    try:
        code = main()
    except SystemExit as exc:
        code = exit_code(exc)
    atexit._run_exitfuncs()  # what atexit handlers there are still run, logging's among them
    logging.shutdown()
    for stream in (sys.stdout, sys.stderr):
        with contextlib.suppress(OSError, ValueError):  # a closed or broken pipe
            stream.flush()
    os._exit(code)
