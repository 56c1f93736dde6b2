"""How a bus process leaves once its node is closed: without the interpreter's teardown.

Every process of a run (the warner, the simulators, the recorder) closes its Zenoh session,
its files and its CAN port itself before `main` returns. What Python would do after that is
free every module object: for the warner (scipy.stats, casadi) that takes 0.2-0.3 s of
CPU, and the rig waits for it at the end of every run. So the console scripts run `main`,
then the exit handlers, flush what is buffered, and end the process with `os._exit`.

`main` itself still returns its exit code, so tests and other callers in the same interpreter
are not affected. An uncaught exception ends the process the same quick way, with its traceback
and code 1: a teardown with a Zenoh session still open can abort in Zenoh's runtime (SIGABRT,
about 1 in 12 with samples arriving), and would free the receiving threads' Python thread
states under them (`rlrws.bus.thread_states`).

A process started by a rig also dies with it (`die_with_parent`): the rig names itself in
`RLRWS_DIE_WITH_PARENT`, so a killed rig never leaves a run's processes waiting for grants
that will not come.
"""

from __future__ import annotations

import atexit
import contextlib
import ctypes
import logging
import os
import signal
import sys
import traceback
from collections.abc import Callable
from typing import NoReturn

from rlrws.bus import thread_states

PARENT_ENV = "RLRWS_DIE_WITH_PARENT"
"""The parent's process id, set by a rig for its children (`die_with_parent`)."""
EXIT_PARENT_GONE = 1
_PR_SET_PDEATHSIG = 1


def signal_on_parent_death(sig: int) -> None:
    """Have the kernel send `sig` to this process when its parent ends (Linux's
    `PR_SET_PDEATHSIG`; nothing elsewhere). Check the parent is still there afterwards: a
    parent gone before is no death to signal."""
    if sys.platform.startswith("linux"):
        with contextlib.suppress(OSError, AttributeError):
            ctypes.CDLL(None, use_errno=True).prctl(_PR_SET_PDEATHSIG, sig)


def die_with_parent() -> None:
    """If `RLRWS_DIE_WITH_PARENT` names this process's parent: get SIGTERM when the parent
    dies (Linux), and if it has died already (while this process imported), leave now.

    The child arms it itself, after its imports: arming it between fork and exec
    (`preexec_fn`) would rule out vfork and make each spawn a fork of the rig, a large
    threaded process, 16 ms apiece plus a copy-on-write fault for every page the rig writes
    to afterwards. The variable is removed, so no grandchild takes it for its own parent."""
    value = os.environ.pop(PARENT_ENV, None)
    if not value:
        return
    try:
        parent = int(value)
    except ValueError:
        print(f"{PARENT_ENV}={value!r} is not a process id: ignored", file=sys.stderr)
        return
    signal_on_parent_death(signal.SIGTERM)
    if os.getppid() != parent:  # checked after arming: no death falls between the two
        print(f"parent process {parent} is gone: not starting", file=sys.stderr)
        os._exit(EXIT_PARENT_GONE)


def exit_code(exc: SystemExit) -> int:
    """The process exit code Python would use for `exc` (a message is printed to stderr)."""
    if exc.code is None:
        return 0
    if isinstance(exc.code, int):
        return exc.code
    print(exc.code, file=sys.stderr)
    return 1


def exit_after(main: Callable[[], int]) -> NoReturn:
    """Run `main` and end the process with its code, skipping the module teardown (and
    first, for a rig's child, `die_with_parent`). Zenoh's receiving threads keep their
    Python thread states (`rlrws.bus.thread_states`): no teardown frees them."""
    die_with_parent()
    thread_states.keep()
    try:
        code = main()
    except SystemExit as exc:
        code = exit_code(exc)
    except Exception:  # noqa: BLE001 - reported as Python would, then the quick exit
        traceback.print_exc()
        code = 1
    atexit._run_exitfuncs()  # what atexit handlers there are still run, logging's among them
    logging.shutdown()
    for stream in (sys.stdout, sys.stderr):
        with contextlib.suppress(OSError, ValueError):  # a closed or broken pipe
            stream.flush()
    os._exit(code)
