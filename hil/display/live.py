"""A run's bus, live: the display's own node on the run's hub, subscribed read-only to the keys
it shows (`hil.display.frames.READS`; the hub grants it nothing else, `hil.run.display_process`).

The node runs in a thread of its own (the project's node runtime, realtime, outside the
lockstep barrier like the recorder: a lockstep run is shown at the rate it produces data) and
hands its frames to the server's event loop in batches. It says what it sees of the run: the
hub out of reach (and it retries), the run going quiet, the rig stopping (the run ended), each
node's state (a warner that stops says `stopping`; one that is killed falls silent; one
that starts is not ready until its core is built).
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import threading
import time
from collections.abc import Callable
from typing import Any

from hil.display.fanout import Fanout
from hil.display.frames import READS, Frame, FrameBuilder, node_frame
from rlrws.bus.envelope import Envelope
from rlrws.bus.node import Node, NodeSettings

log = logging.getLogger(__name__)
FLUSH_S = 0.05
"""How often (wall seconds) the node hands what it built to the server: as the replay's step."""
QUIET_S = 5.0
"""No message for this long (wall seconds) and the page is told the run is quiet: ended, or
stalled. A running run sends truth ten times a simulated second."""
RETRY_S = 1.0
"""How long to wait before trying the hub again."""
SILENT_S = 3.0
"""No heartbeat from a node for this long (wall seconds; every node sends one a second) and
the pages are told it is silent: killed (a restart by a rig fault is a kill and a start, no
`stopping`), or frozen."""
RIG = "rig"


class LiveSource:
    """A run's bus played into a `Fanout`, from the node of `settings`."""

    kind = "live"

    def __init__(
        self, settings: NodeSettings, wall_s: Callable[[], float] = time.monotonic
    ) -> None:
        self.settings = settings
        self._wall_s = wall_s
        self._beats_s: dict[str, float] = {}
        self._silent: set[str] = set()
        self._builder = FrameBuilder(utc_epoch=settings.utc_epoch)
        self._pending: list[Frame] = []
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._node: Node | None = None
        self._last_wall_s: float | None = None
        self._state = ""
        self._loop: asyncio.AbstractEventLoop | None = None
        self._fanout: Fanout | None = None

    def hello(self) -> Frame:
        bus = self.settings.bus
        return {
            "type": "hello",
            "source": "live",
            "label": ", ".join(bus.endpoints),
            "run_id": bus.run_id,
        }

    def control(self, message: dict[str, Any]) -> None:
        raise ValueError("a live run takes no controls")

    async def run(self, fanout: Fanout) -> None:
        """Run the node's thread and forward its frames until cancelled."""
        self._loop = asyncio.get_running_loop()
        self._fanout = fanout
        thread = threading.Thread(target=self._serve, name="display-node", daemon=True)
        thread.start()
        try:
            await asyncio.Event().wait()
        finally:
            self.stop()
            await asyncio.to_thread(thread.join, 3.0)

    def stop(self) -> None:
        self._stop.set()
        if self._node is not None:
            self._node.stop()

    # ---- the node's thread ---------------------------------------------------------------

    def _serve(self) -> None:
        while not self._stop.is_set():
            try:
                node = Node(self.settings)
            except (ConnectionError, ValueError) as err:
                self._say("unreachable", f"cannot reach the run's bus: {err}")
                self._stop.wait(RETRY_S)
                continue
            for key in READS:
                node.subscribe(key, self.on_message, sends=False)
            node.timer(FLUSH_S, self._flush, sends=False)
            self._node = node
            try:
                node.start()  # its name checked with the hub: the subscriptions are there
                self._say("connected", "connected to the run's bus, waiting for data")
                node.run()
            except RuntimeError as err:  # NameInUseError: another display of this name
                node.close()
                self._say("unreachable", str(err))
                self._stop.wait(RETRY_S)
            finally:
                self._node = None

    def on_message(self, payload: bytes, meta: Envelope) -> None:
        """A message of the run (the node's handler, in its thread)."""
        frames = self._builder.frames(meta.key, meta.publisher, payload, meta.created_s)
        self._last_wall_s = now_s = self._wall_s()
        if meta.key.startswith("node/"):
            self._beats_s[meta.publisher] = now_s
            if meta.publisher in self._silent:  # heard again: its state as it says
                self._silent.discard(meta.publisher)
                back = self._builder.node_frame(meta.publisher)
                frames = [f for f in frames if f["type"] != "node"] + ([back] if back else [])
        elif self._state != "live":
            self._say("live", "live")  # data again: a heartbeat alone is a run stopping
        for frame in frames:
            if frame["type"] == "node" and frame["name"] == RIG and frame["state"] == "stopping":
                self._say("ended", "the run has ended")
        with self._lock:
            self._pending += frames

    def _flush(self, _now_s: float) -> None:
        self._hand_over(self.due_frames())

    def due_frames(self) -> list[Frame]:
        """What to hand over now: the frames built since the last time, and what the silence
        of the run or of a node says (the node's timer, in its thread)."""
        now_s = self._wall_s()
        last = self._last_wall_s
        if self._state == "live" and last is not None and now_s - last > QUIET_S:
            self._say("quiet", f"no data for {QUIET_S:g} s: the run has ended or stalled")
        silent = [
            node_frame(name, "silent", False, f"no heartbeat for {SILENT_S:g} s")
            for name, beat_s in sorted(self._beats_s.items())
            if now_s - beat_s > SILENT_S and name not in self._silent
        ]
        self._silent.update(f["name"] for f in silent)
        with self._lock:
            frames, self._pending = [*self._pending, *silent], []
        return frames

    def _say(self, state: str, text: str) -> None:
        if state == self._state:
            return
        self._state = state
        frame = {"type": "run", "state": state, "text": text}
        with self._lock:
            self._pending.append(frame)
        if state != "live":  # no timer runs while the node is not up
            with self._lock:
                frames, self._pending = self._pending, []
            self._hand_over(frames)

    def _hand_over(self, frames: list[Frame]) -> None:
        if frames and self._loop is not None and self._fanout is not None:
            with contextlib.suppress(RuntimeError):  # the loop has closed: the server is done
                self._loop.call_soon_threadsafe(self._fanout.publish, frames)
