"""A run's recording on one clock: every message of every channel (the hub's heartbeat
included, whose node is on the wall clock) is stamped on the run's time, between the run's
UTC epoch and the end of its scenario, in log and publish time."""

from __future__ import annotations

import pytest
from mcap.reader import make_reader
from support.shared_runs import SharedRuns

pytestmark = pytest.mark.hil

LINGER_S = 1.0
"""What may come after the scenario's last step: the messages in flight then (their latency)
and the processes' last heartbeats."""


def test_every_channel_of_a_lockstep_recording_lies_within_the_runs_span(
    shared_runs: SharedRuns,
) -> None:
    result = shared_runs.run_ok("single-red")
    duration_s = result.metrics["duration_s"]
    with (result.out_dir / "recording.mcap").open("rb") as f:
        reader = make_reader(f)
        epoch_ns = next(
            int(m.metadata["utc_epoch_ns"]) for m in reader.iter_metadata() if m.name == "rlrws"
        )
        outside: dict[str, tuple[float, float]] = {}
        topics = set()
        for _schema, channel, message in reader.iter_messages():
            topics.add(channel.topic)
            for ns in (message.log_time, message.publish_time):
                t_s = (ns - epoch_ns) / 1e9
                if not 0.0 <= t_s <= duration_s + LINGER_S:
                    outside[channel.topic] = (t_s, duration_s)
    assert any("/hub/node/hub/status" in t for t in topics)  # the hub's heartbeat is there
    assert not outside, outside
