"""Reading a run's recording in tests: its decoded views made on first use, the decoded
messages of a topic, the SPaTs on the air with their creation times."""

from __future__ import annotations

import json
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from mcap.reader import make_reader

from rlrws.bus.recording_views import ensure_decoded


def decoded_recording(run_dir: Path) -> Path:
    """The run's `recording.mcap`, with its decoded channels and fixes added if it has none
    yet (a run keeps raw frames only unless asked: `run_scenario(decode=True)`)."""
    path = run_dir / "recording.mcap"
    assert ensure_decoded(path), f"{path} could not be decoded"
    return path


def messages(run_dir: Path, topic: str) -> Iterator[dict[str, Any]]:
    with decoded_recording(run_dir).open("rb") as stream:
        for _schema, _channel, msg in make_reader(stream).iter_messages(topics=[topic]):
            yield json.loads(msg.data)


def air_spats(air: list[dict[str, Any]]) -> list[tuple[float, dict[str, Any]]]:
    return [
        (m["created_s"], m["message"]["value"]["SPAT"])
        for m in air
        if "SPAT" in m["message"]["value"]
    ]


def within(t: float, start: float, end: float) -> bool:
    return start <= t < end
