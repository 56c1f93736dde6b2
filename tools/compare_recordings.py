"""Compare two runs' recordings channel by channel: the same messages with the same times.

A change to how messages travel (batching, the recorder) must leave a lockstep run's
recording as it was. This compares the raw channels (`/raw/<publisher>/<key>`) of two
`recording.mcap` files: per channel the messages as (log_time, publish_time, sequence,
payload), sorted, since only the order between channels in the file may differ. Two things of
a run are wall-clock and are left out: heartbeats (`node/<name>/status`, paced by the wall
clock: their counts are listed) and a warning's `solve_ms` (the MPC's measured solve time).

    python tools/compare_recordings.py BEFORE.mcap AFTER.mcap

Exit status 0 when every other channel is identical, 1 otherwise.
"""

from __future__ import annotations

import base64
import json
import sys
from collections import defaultdict
from pathlib import Path

from mcap.reader import make_reader

Message = tuple[int, int, int, bytes]
WALL_CLOCK_FIELDS = ("solve_ms",)


def _payload(topic: str, data: bytes) -> bytes:
    """A raw message's payload, without the wall-clock fields of a warning."""
    if not topic.endswith("/warning"):
        return data
    body = json.loads(data)
    payload = json.loads(base64.b64decode(body["data"]))
    for field in WALL_CLOCK_FIELDS:
        payload.pop(field, None)
    return json.dumps(payload, sort_keys=True).encode()


def raw_channels(path: Path) -> dict[str, list[Message]]:
    """Every raw channel's messages, sorted."""
    channels: dict[str, list[Message]] = defaultdict(list)
    with path.open("rb") as file:
        for _schema, channel, message in make_reader(file).iter_messages():
            if channel.topic.startswith("/raw/"):
                channels[channel.topic].append(
                    (
                        message.log_time,
                        message.publish_time,
                        message.sequence,
                        _payload(channel.topic, message.data),
                    )
                )
    return {topic: sorted(messages) for topic, messages in channels.items()}


def _is_heartbeat(topic: str) -> bool:
    return "/node/" in topic and topic.endswith("/status")


def main(argv: list[str]) -> int:
    if len(argv) != 2:
        print(__doc__, file=sys.stderr)
        return 2
    before, after = (raw_channels(Path(arg)) for arg in argv)
    same = True
    for topic in sorted(before.keys() | after.keys()):
        old, new = before.get(topic, []), after.get(topic, [])
        if _is_heartbeat(topic):
            print(f"      {topic}: {len(old)} / {len(new)} (heartbeats: wall-clock paced)")
            continue
        equal = old == new
        same &= equal
        print(f"{'same' if equal else 'DIFF'}  {topic}: {len(old)} / {len(new)}")
    print("every channel identical" if same else "recordings differ")
    return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
