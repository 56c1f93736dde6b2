"""What each worker process of the embedded cluster does first (a dask preload).

A terminal's Ctrl-C is a SIGINT to every process of the campaign's group. The campaign's own
process answers it: it stops handing out points, stores what finished and closes the
cluster, workers first; each point's fork stops its run as on Ctrl-C
(`hil.campaign.forkserver`). A worker process interrupted by the same signal would instead
die under its own Nanny, printing dask's tracebacks and losing its scheduler, so it ignores
SIGINT (its fork server inherits that; the points' forks take it back).
"""

from __future__ import annotations

import signal
from typing import Any

PRELOAD = __name__
"""The module's name, as `LocalCluster(preload=[...])` takes it."""


def dask_setup(worker: Any) -> None:  # noqa: ARG001 - dask's preload signature
    signal.signal(signal.SIGINT, signal.SIG_IGN)
