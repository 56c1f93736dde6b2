"""Callbacks in Zenoh's receiving thread, and what each sees of its thread's state
(`python -m support.thread_state_probe keep|plain N`): prints, as JSON, each callback's count
of callbacks before it in the same thread state, read from a `threading.local`. A process of
its own, as `rlrws.bus.thread_states.keep` is only for a process that ends with `os._exit`."""

from __future__ import annotations

import json
import os
import sys
import threading
import time

import zenoh

from rlrws.bus import thread_states
from rlrws.bus.config import BusSettings, free_port, open_session
from rlrws.bus.node import direct_callback

WAIT_S = 20.0


def probe(n: int) -> list[int]:
    """`n` samples from one session to another over loopback TCP; each callback's count."""
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    listener = open_session(BusSettings(endpoints=[endpoint], listen=True, mode="peer"))
    talker = open_session(BusSettings(endpoints=[endpoint], mode="peer"))
    local = threading.local()
    seen: list[int] = []
    done = threading.Event()

    def on_sample(_sample: zenoh.Sample) -> None:
        before = getattr(local, "calls", 0)
        local.calls = before + 1
        seen.append(before)
        if len(seen) == n:
            done.set()

    listener.declare_subscriber("probe/key", direct_callback(on_sample))
    publisher = talker.declare_publisher("probe/key")
    time.sleep(0.5)  # the talker learns of the subscription
    for _ in range(n):
        publisher.put(b"x")
        time.sleep(0.002)  # one sample a callback, not a batch of them
    done.wait(WAIT_S)
    talker.close()
    listener.close()
    return seen


if __name__ == "__main__":
    if sys.argv[1] == "keep":
        thread_states.keep()
    print(json.dumps(probe(int(sys.argv[2]))))
    sys.stdout.flush()
    os._exit(0)
