"""tools/compare_recordings.py: the same messages pass in any order between channels; a
changed time or payload fails; heartbeats and a warning's solve time are the wall clock's."""

from __future__ import annotations

import json
from collections.abc import Sequence
from datetime import UTC, datetime
from pathlib import Path

import pytest
from support.tools import load_tool

from rlrws.bus import mcap_format
from rlrws.bus.envelope import Envelope
from rlrws.bus.recorder import McapSink

compare_recordings = load_tool("compare_recordings")

Written = tuple[str, str, int, float, bytes]  # publisher, key, seq, delivered_s, payload


def _warning(solve_ms: float) -> bytes:
    return json.dumps({"value": 40.0, "solve_ms": solve_ms}).encode()


def _recording(path: Path, messages: Sequence[Written]) -> Path:
    sink = McapSink(path, {}, mcap_format.epoch_ns(datetime(2026, 6, 1, tzinfo=UTC)))
    for publisher, key, seq, delivered_s, payload in messages:
        sink.write(
            Envelope(publisher, seq, delivered_s - 0.15, delivered_s, key), delivered_s, payload
        )
    sink.finish()
    return path


BASE: list[Written] = [
    ("rsu-sim", "v2x/air", 0, 0.15, b"spat"),
    ("obu-sim", "can/vehicle", 0, 0.2, b"frame"),
    ("rlrws-warner", "warner/warning", 0, 1.15, _warning(0.4)),
    ("rsu-sim", "node/rsu-sim/status", 0, 1.15, b"{}"),
]


def test_the_same_messages_in_another_order_between_channels_pass(tmp_path: Path) -> None:
    before = _recording(tmp_path / "a.mcap", BASE)
    # another order in the file, another solve time, one more heartbeat
    later = [BASE[1], BASE[0], (*BASE[2][:4], _warning(9.0)), BASE[3], BASE[3]]
    after = _recording(tmp_path / "b.mcap", later)
    assert compare_recordings.main([str(before), str(after)]) == 0


@pytest.mark.parametrize(
    "changed",
    [("rsu-sim", "v2x/air", 0, 0.16, b"spat"), ("rsu-sim", "v2x/air", 0, 0.15, b"spaT")],
    ids=["log time", "payload"],
)
def test_a_changed_time_or_payload_fails(tmp_path: Path, changed: Written) -> None:
    before = _recording(tmp_path / "a.mcap", BASE)
    after = _recording(tmp_path / "b.mcap", [changed, *BASE[1:]])
    assert compare_recordings.main([str(before), str(after)]) == 1
