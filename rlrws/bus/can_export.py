"""A recording's CAN frames as a CAN log python-can's tools read (`rlrws-record --export-can`).

Every frame of a recording's raw `can/*` channels (the OBU's vehicle frames, the warner's
cluster frame: all that was on the virtual CAN bus) goes, in delivery order, through
python-can's writer for the output's suffix (`can.Logger`: `.blf`, `.asc`, `.log`, `.csv`,
...). Each frame is stamped with its delivery time in Unix seconds (the recording's UTC epoch
plus the run clock's time), so the log lines up with other logs of the same drive, and carries
its bus channel (`vehicle`) and the direction the recorder saw (received). The log is written
beside its destination and moved there once complete: an export that fails leaves nothing.
"""

from __future__ import annotations

import contextlib
import os
from pathlib import Path

import can
from mcap.exceptions import McapError
from mcap.reader import make_reader

from rlrws.bus.can_zenoh import CanFrameError, decode_can_frame
from rlrws.bus.mcap_format import raw_payload

CAN_PREFIX = "can/"
SUFFIXES = (".asc", ".blf", ".csv", ".log", ".txt")
"""The formats python-can writes without extra packages (`can.Logger` by suffix)."""


class CanExportError(ValueError):
    """The recording cannot be read or holds a frame that is none, or the output's format is
    not one python-can writes; the message names which."""


def export_can(recording: Path, out: Path) -> int:
    """Write `recording`'s CAN frames to `out` (its suffix picks the format); the number of
    frames written. CanExportError naming what was wrong; nothing is written then."""
    if out.suffix.lower() not in SUFFIXES:
        raise CanExportError(
            f"{out}: a CAN log is one of {', '.join(SUFFIXES)} (python-can's writers)"
        )
    partial = out.with_name(f".{out.stem}.partial{out.suffix}")
    try:
        count = _write(recording, partial)
        os.replace(partial, out)
    finally:
        with contextlib.suppress(FileNotFoundError):
            partial.unlink()
    return count


def _write(recording: Path, out: Path) -> int:
    try:
        source = recording.open("rb")
    except OSError as err:
        raise CanExportError(f"cannot read {recording}: {err.strerror}") from None
    count = 0
    with source, can.Logger(str(out)) as log:
        try:
            reader = make_reader(source)
            for _schema, channel, message in reader.iter_messages(log_time_order=True):
                key = channel.metadata.get("key", "")
                if not (channel.topic.startswith("/raw/") and key.startswith(CAN_PREFIX)):
                    continue
                frame = decode_can_frame(raw_payload(message.data))
                frame.timestamp = message.log_time / 1e9
                frame.channel = key.removeprefix(CAN_PREFIX)
                frame.is_rx = True
                log.on_message_received(frame)
                count += 1
        except (McapError, CanFrameError, ValueError, EOFError) as err:
            raise CanExportError(f"{recording}: not a recording with CAN frames ({err})") from None
    return count
