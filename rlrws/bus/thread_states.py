"""Python thread states for Zenoh's receiving threads, kept from one callback to the next.

zenoh-python runs a direct callback (`rlrws.bus.node.direct_callback`) in Zenoh's own
receiving thread, a thread Python did not start, and takes the GIL for it with
`PyGILState_Ensure`. On such a thread that makes a fresh thread state for each callback and
frees it when the callback returns, the state's 16 KiB frame stack mapped and unmapped with
it: two system calls and a page fault per message received. On a 2-core VM, a sample every
0.3 ms from another process over loopback TCP cost its subscriber 84-108 us of CPU, 64-74 us
with the state kept; `tests/rlrws/bus/test_thread_states.py` shows both behaviours. One
`PyGILState_Ensure` more, made by the thread in its first callback and never released,
keeps its state alive between callbacks, as a thread started by Python keeps its own.

Only for a process that never tears its interpreter down: a process that ends with
`os._exit` once its sessions are closed (`rlrws.bus.process_exit.exit_after`, a fork server's
child). A teardown frees every other thread's state while the receiving threads still hold
theirs, which a later callback would use. Callbacks made before `keep()` are unaffected.
"""

from __future__ import annotations

import ctypes
import threading
from collections.abc import Callable
from typing import TypeVar

_T = TypeVar("_T")

_ensure = ctypes.pythonapi.PyGILState_Ensure
_kept = threading.local()
_keeping = False


def keep() -> None:
    """From now on, the callbacks `kept` wraps keep their thread's state (this process ends
    with `os._exit`: see the module's docstring)."""
    global _keeping
    _keeping = True


def kept(callback: Callable[[_T], None]) -> Callable[[_T], None]:
    """`callback`, keeping its thread's state from its first call on, where `keep` was
    called before; `callback` itself otherwise."""
    if not _keeping:
        return callback

    def keeping_state(arg: _T) -> None:
        if not getattr(_kept, "state", False):  # this thread's first callback
            _ensure()  # never released: the state outlives the callback
            _kept.state = True
        callback(arg)

    return keeping_state
