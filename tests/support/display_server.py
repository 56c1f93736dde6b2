"""The display's app served in a thread of the test (uvicorn on a free loopback port), and a
plain WebSocket client's view of it: what the pages get, without a browser."""

from __future__ import annotations

import contextlib
import json
import socket
import threading
import time
from collections.abc import Callable, Iterator
from typing import Any

import uvicorn
from starlette.applications import Starlette
from websockets.sync.client import ClientConnection

STARTUP_TIMEOUT_S = 10.0


@contextlib.contextmanager
def serving(app: Starlette) -> Iterator[int]:
    """Serve `app` on 127.0.0.1 while the context lasts; its port."""
    sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    sock.bind(("127.0.0.1", 0))
    config = uvicorn.Config(app, log_level="warning", lifespan="on", ws="websockets-sansio")
    server = uvicorn.Server(config)
    thread = threading.Thread(target=server.run, kwargs={"sockets": [sock]}, daemon=True)
    thread.start()
    deadline = time.monotonic() + STARTUP_TIMEOUT_S
    while not server.started:
        if time.monotonic() > deadline or not thread.is_alive():
            raise RuntimeError("the display's app did not start")
        time.sleep(0.01)
    try:
        yield int(sock.getsockname()[1])
    finally:
        server.should_exit = True
        thread.join(STARTUP_TIMEOUT_S)
        sock.close()


def frames_until(
    ws: ClientConnection, wanted: Callable[[dict[str, Any]], bool], timeout_s: float = 10.0
) -> list[dict[str, Any]]:
    """The frames received until one for which `wanted(frame)` holds (that one last);
    TimeoutError if none comes within `timeout_s` (a bound on a broken test, not a timing)."""
    seen: list[dict[str, Any]] = []
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        for frame in json.loads(ws.recv(timeout=timeout_s))["frames"]:
            seen.append(frame)
            if wanted(frame):
                return seen
    raise TimeoutError(f"no such frame among {len(seen)}")
