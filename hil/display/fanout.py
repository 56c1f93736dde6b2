"""The frames of one source to every page connected: what came so far for a page that joins
late (the space-time diagram needs the past), then each batch as it comes.

One WebSocket message is one batch, `{"frames": [...]}` (docs/display.md, "Protocol"). Runs
in the server's event loop only; a source in another thread hands its frames over with
`call_soon_threadsafe`.
"""

from __future__ import annotations

import asyncio
from collections import deque

from hil.display.frames import Frame

LOG_FRAMES = 40_000
"""The most frames kept for a page that connects late: a 10 min realtime run's truth and
warnings (the diagram shows the last minute; older frames only fill its history)."""
CLIENT_BACKLOG = 2_000
"""The most batches waiting for one page: a page further behind is dropped (it reconnects
and gets the log afresh) rather than let the server's memory grow."""


class Fanout:
    """The batches of one source to every connected page."""

    def __init__(self, hello: Frame) -> None:
        self.hello = hello
        self._log: deque[Frame] = deque(maxlen=LOG_FRAMES)
        self._clients: set[asyncio.Queue[list[Frame] | None]] = set()

    def publish(self, frames: list[Frame]) -> None:
        """Send a batch to every page, and keep it for those that join later."""
        if not frames:
            return
        self._log.extend(frames)
        for queue in list(self._clients):
            if queue.qsize() >= CLIENT_BACKLOG:
                self._clients.discard(queue)
                queue.put_nowait(None)  # the page is told to go; it reconnects
            else:
                queue.put_nowait(frames)

    def reset(self, frames: list[Frame]) -> None:
        """Start again from `frames` (a seek): every page clears what it drew and gets them."""
        self._log.clear()
        self._log.extend(frames)
        for queue in self._clients:
            queue.put_nowait([{"type": "reset"}, *frames])

    def attach(self) -> asyncio.Queue[list[Frame] | None]:
        """A new page's queue: the hello, then the log so far, then what comes."""
        queue: asyncio.Queue[list[Frame] | None] = asyncio.Queue()
        queue.put_nowait([self.hello, {"type": "reset"}, *self._log])
        self._clients.add(queue)
        return queue

    def detach(self, queue: asyncio.Queue[list[Frame] | None]) -> None:
        self._clients.discard(queue)
