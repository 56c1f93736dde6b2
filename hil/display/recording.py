"""A recording's messages as the display reads them: the raw channels of the keys it shows.

Every recording has its raw channels (`rlrws.bus.mcap_format`: the payload exactly as sent,
with the envelope's times); the decoded views are optional (`rlrws-hil run --decode`), so the
display reads the raw ones and decodes on demand with the same models a live display uses
(`hil.display.frames`): a raw-only recording and a decoded one show the same.
"""

from __future__ import annotations

import fnmatch
import struct
from dataclasses import dataclass
from datetime import datetime
from pathlib import Path

from mcap.exceptions import McapError
from mcap.reader import make_reader

from hil.display.frames import READS
from rlrws.bus import mcap_format

NS_PER_S = 1_000_000_000


class RecordingError(ValueError):
    """A recording that is missing, unreadable or holds nothing the display shows."""


@dataclass(frozen=True, slots=True)
class Sample:
    """One message of the run: on the run clock at `t_s` (its delivery), as sent."""

    t_s: float
    suffix: str
    publisher: str
    payload: bytes
    created_s: float


@dataclass(frozen=True, slots=True)
class Recording:
    """The messages the display shows, in delivery order, and the run clock's UTC epoch."""

    path: Path
    samples: tuple[Sample, ...]
    utc_epoch: datetime | None
    run_id: str
    skipped: int = 0
    """Raw messages that are not a raw payload (not JSON, no base64 `data`): left out."""

    @property
    def start_s(self) -> float:
        return self.samples[0].t_s

    @property
    def end_s(self) -> float:
        return self.samples[-1].t_s


def shown(suffix: str) -> bool:
    """Whether the display reads messages on `suffix` (`READS`, with its wildcards)."""
    return any(fnmatch.fnmatchcase(suffix, pattern) for pattern in READS)


def _heartbeats_within(samples: list[Sample]) -> list[Sample]:
    """The samples with every heartbeat within the run's data: a node outside the barrier
    (the hub) stamps its heartbeats with its wall clock (`rlrws.bus.recorder`), which in a
    lockstep run's recording lies far past its end; such a heartbeat is taken at the nearest
    end of the data."""
    data = [s.t_s for s in samples if not s.suffix.startswith("node/")]
    if not data:
        return samples
    first, last = min(data), max(data)
    return [
        s
        if not s.suffix.startswith("node/") or first <= s.t_s <= last
        else Sample(min(max(s.t_s, first), last), s.suffix, s.publisher, s.payload, s.created_s)
        for s in samples
    ]


def load_recording(path: Path) -> Recording:
    """The shown messages of the recording at `path`; RecordingError naming the file and what
    is wrong (missing, not MCAP, no raw channel of a shown key)."""
    path = Path(path)
    try:
        with path.open("rb") as file:
            return _read(path, file)
    except OSError as err:
        raise RecordingError(f"cannot read recording {path}: {err.strerror}") from None
    except (McapError, ValueError, KeyError, EOFError, struct.error) as err:
        if isinstance(err, RecordingError):
            raise
        raise RecordingError(f"{path} is not a readable MCAP recording: {err}") from None


def _read(path: Path, file: object) -> Recording:
    reader = make_reader(file)  # type: ignore[arg-type]
    metadata = next(
        (m.metadata for m in reader.iter_metadata() if m.name == mcap_format.METADATA_NAME), {}
    )
    epoch_text = metadata.get("utc_epoch")
    utc_epoch = datetime.fromisoformat(epoch_text) if epoch_text else None
    epoch_ns = int(metadata.get("utc_epoch_ns", "0"))
    samples: list[Sample] = []
    skipped = 0
    for _schema, channel, message in reader.iter_messages(log_time_order=False):
        publisher, suffix = channel.metadata.get("publisher"), channel.metadata.get("key")
        if not channel.topic.startswith("/raw/") or publisher is None or suffix is None:
            continue
        if not shown(suffix):
            continue
        try:
            payload = mcap_format.raw_payload(message.data)
            times = mcap_format.raw_times(message.data)
        except ValueError:  # one torn message: the others are shown
            skipped += 1
            continue
        t_s = (message.log_time - epoch_ns) / NS_PER_S
        created_s = times[0] if times is not None else (message.publish_time - epoch_ns) / NS_PER_S
        samples.append(Sample(t_s, suffix, publisher, payload, created_s))
    if not samples:
        raise RecordingError(f"{path} holds no raw channel the display shows ({', '.join(READS)})")
    samples = _heartbeats_within(samples)
    samples.sort(key=lambda s: s.t_s)  # stable: a key's messages keep their order
    return Recording(path, tuple(samples), utc_epoch, metadata.get("run_id", ""), skipped)
