"""A recording replayed to the pages at x1 to x20 of the run clock, with pause and seek.

The position on the run clock moves at `speed` times the wall clock while playing; each step
sends the frames of the messages delivered up to it. A seek rebuilds the frames of everything
before the new position at once (the diagram's past) and plays on from there. At the end the
replay says so and waits (a seek plays it again).
"""

from __future__ import annotations

import asyncio
import time
from collections.abc import Callable
from typing import Any

from hil.display.fanout import Fanout
from hil.display.frames import Frame, FrameBuilder
from hil.display.recording import Recording

MIN_SPEED = 1.0
MAX_SPEED = 20.0
STEP_S = 0.05
"""How often (wall seconds) the replay sends what fell due: 20 batches a second, as smooth as
the page repaints and a few hundred frames a second at x20."""
CLOCK_EVERY_S = 0.25
"""How often (wall seconds) the replay tells the pages where it is (its slider)."""


class ControlError(ValueError):
    """A control message the replay cannot follow (unknown action, speed out of range)."""


class ReplaySource:
    """A recording played into a `Fanout`. `wall_s`: the wall clock (a test's own)."""

    kind = "replay"

    def __init__(
        self,
        recording: Recording,
        speed: float = MIN_SPEED,
        wall_s: Callable[[], float] = time.monotonic,
    ) -> None:
        self.recording = recording
        self.speed = check_speed(speed)
        self.paused = False
        self._wall_s = wall_s
        self._builder = self._new_builder()
        self._next = 0
        self.position_s = recording.start_s
        self._ended_said = False
        self._fanout: Fanout | None = None
        self._last_wall_s = wall_s()

    def hello(self) -> Frame:
        rec = self.recording
        return {
            "type": "hello",
            "source": "replay",
            "label": rec.path.name,
            "run_id": rec.run_id,
            "start_s": rec.start_s,
            "end_s": rec.end_s,
            "min_speed": MIN_SPEED,
            "max_speed": MAX_SPEED,
        }

    def _new_builder(self) -> FrameBuilder:
        return FrameBuilder(utc_epoch=self.recording.utc_epoch)

    def clock_frame(self) -> Frame:
        return {
            "type": "clock",
            "t_s": self.position_s,
            "speed": self.speed,
            "paused": self.paused,
            "start_s": self.recording.start_s,
            "end_s": self.recording.end_s,
        }

    def due(self, until_s: float) -> list[Frame]:
        """The frames of the messages delivered up to `until_s` not sent yet."""
        frames: list[Frame] = []
        samples = self.recording.samples
        while self._next < len(samples) and samples[self._next].t_s <= until_s:
            s = samples[self._next]
            frames += self._builder.frames(s.suffix, s.publisher, s.payload, s.created_s)
            self._next += 1
        return frames

    def seek(self, t_s: float) -> list[Frame]:
        """Move to `t_s` (clipped to the recording): the frames of everything before it."""
        rec = self.recording
        self.position_s = min(max(t_s, rec.start_s), rec.end_s)
        self._builder = self._new_builder()
        self._next = 0
        self._ended_said = False
        return [*self.due(self.position_s), self.clock_frame()]

    def control(self, message: dict[str, Any]) -> None:
        """Follow a page's control message (`play`, `pause`, `speed`, `seek`)."""
        action = message.get("action")
        if action == "pause":
            self.paused = True
        elif action == "play":
            if self.position_s >= self.recording.end_s:
                self._reset(self.seek(self.recording.start_s))
            self._last_wall_s = self._wall_s()  # the time paused does not count
            self.paused = False
        elif action == "speed":
            self.speed = check_speed(message.get("value"))
        elif action == "seek":
            value = message.get("t_s")
            if not isinstance(value, int | float):
                raise ControlError(f"seek needs a number t_s, got {value!r}")
            self._reset(self.seek(float(value)))
            return
        else:
            raise ControlError(f"unknown control action {action!r}")
        if self._fanout is not None:
            self._fanout.publish([self.clock_frame()])

    def _reset(self, frames: list[Frame]) -> None:
        if self._fanout is not None:
            self._fanout.reset(frames)

    async def run(self, fanout: Fanout) -> None:
        """Play into `fanout` until cancelled."""
        self._fanout = fanout
        fanout.reset(self.seek(self.recording.start_s))
        self._last_wall_s = self._wall_s()
        last_clock = -CLOCK_EVERY_S
        while True:
            await asyncio.sleep(STEP_S)
            wall = self._wall_s()
            if not self.paused:
                step_s = (wall - self._last_wall_s) * self.speed
                self.position_s = min(self.recording.end_s, self.position_s + step_s)
            self._last_wall_s = wall
            frames = self.due(self.position_s)
            if wall - last_clock >= CLOCK_EVERY_S or frames:
                frames.append(self.clock_frame())
                last_clock = wall
            if self.position_s >= self.recording.end_s and not self._ended_said:
                self._ended_said = True
                frames.append({"type": "run", "state": "ended", "text": "end of the recording"})
            fanout.publish(frames)

    def stop(self) -> None:
        """Nothing to release: the task is cancelled with the server."""


def check_speed(value: object) -> float:
    """A replay speed: a number from x1 to x20; ControlError otherwise."""
    if not isinstance(value, int | float) or not MIN_SPEED <= float(value) <= MAX_SPEED:
        raise ControlError(f"replay speed must be {MIN_SPEED:g} to {MAX_SPEED:g}, got {value!r}")
    return float(value)
