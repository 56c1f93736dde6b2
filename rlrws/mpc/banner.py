"""qpOASES's licence banner, once per process.

qpOASES writes its copyright and licence notice to the C stdout whenever casadi creates one of
its solvers and again at each solver's first solve, whatever its `printLevel`: a warner with
its formulations and shadows printed it six times into its log, and a bench or a test process
as often onto the user's terminal. `banner_once` runs those calls with the C stdout (file
descriptor 1) caught; the first notice of the process passes, with anything else they wrote,
and the notice's repeats are dropped. Nothing but the repeated notice is ever dropped.
"""

from __future__ import annotations

import contextlib
import os
import sys
import tempfile
from collections.abc import Iterator

QPOASES_BANNER_START = "\nqpOASES -- An Implementation of the Online Active Set Strategy."
QPOASES_BANNER_END = "See the GNU Lesser General Public License for more details.\n\n"

_shown = False
"""Whether this process has passed the notice once (a forked child keeps its parent's)."""


def strip_repeats(text: str) -> str:
    """`text` with every notice after the process's first one cut out."""
    global _shown
    out: list[str] = []
    rest = text
    while (start := rest.find(QPOASES_BANNER_START)) >= 0:
        end = rest.find(QPOASES_BANNER_END, start)
        if end < 0:
            break  # not a whole notice: keep it as it is
        end += len(QPOASES_BANNER_END)
        out.append(rest[: end if not _shown else start])
        _shown = True
        rest = rest[end:]
    out.append(rest)
    return "".join(out)


@contextlib.contextmanager
def banner_once() -> Iterator[None]:
    """Run the block with file descriptor 1 caught, then write what it wrote there minus the
    notice's repeats (`strip_repeats`). Where descriptor 1 cannot be redirected (closed), the
    block runs as it is."""
    try:
        sys.stdout.flush()
        saved = os.dup(1)
    except (OSError, ValueError):
        yield
        return
    with tempfile.TemporaryFile() as caught:
        os.dup2(caught.fileno(), 1)
        try:
            yield
        finally:
            os.dup2(saved, 1)
            os.close(saved)
            caught.seek(0)
            text = strip_repeats(caught.read().decode("utf-8", errors="replace"))
            if text:
                os.write(1, text.encode("utf-8"))
