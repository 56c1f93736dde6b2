"""The envelope every sample carries in its Zenoh attachment.

Layout (little endian, 29 bytes + name): magic `RW`, version u8, seq u64, created_s f64,
deliver_at_s f64, name length u16, publisher name UTF-8. Binary so that a 10 Hz SPaT does not
pay a JSON parse per hop; the key is not in it because Zenoh carries the key.
"""

from __future__ import annotations

import math
import struct
from dataclasses import dataclass

_MAGIC = b"RW"
_VERSION = 1
_HEAD = struct.Struct("<2sBQddH")
MAX_NAME_BYTES = 256


class EnvelopeError(ValueError):
    """An attachment that is not a valid envelope (counted and dropped by receivers)."""


@dataclass(frozen=True, slots=True)
class Envelope:
    """Who sent a message, its per-(publisher, key) sequence number and its two times.

    `created_s` is stamped by the emitter before any link delay; `deliver_at_s` is created plus
    the emulated link delay. `key` is the key suffix under the run prefix; it is filled in from
    the sample's key on receipt and is not part of the attachment bytes. So is `arrived_s`, the
    receiving node's clock when the message arrived (lockstep: when its barrier released it):
    an input's age counts from it, not from when a handler got round to it.
    """

    publisher: str
    seq: int
    created_s: float
    deliver_at_s: float
    key: str = ""
    arrived_s: float | None = None


def encode(envelope: Envelope) -> bytes:
    """Serialise an envelope into attachment bytes."""
    name = envelope.publisher.encode("utf-8")
    if len(name) > MAX_NAME_BYTES:
        raise EnvelopeError(f"publisher name longer than {MAX_NAME_BYTES} bytes")
    head = _HEAD.pack(
        _MAGIC, _VERSION, envelope.seq, envelope.created_s, envelope.deliver_at_s, len(name)
    )
    return head + name


def decode(data: bytes | None, key: str = "") -> Envelope:
    """Parse attachment bytes; EnvelopeError naming the defect for anything malformed."""
    if data is None:
        raise EnvelopeError("sample has no attachment")
    if len(data) < _HEAD.size:
        raise EnvelopeError(f"attachment of {len(data)} bytes is shorter than {_HEAD.size}")
    magic, version, seq, created_s, deliver_at_s, name_len = _HEAD.unpack_from(data)
    if magic != _MAGIC:
        raise EnvelopeError(f"attachment magic {magic!r} is not {_MAGIC!r}")
    if version != _VERSION:
        raise EnvelopeError(f"envelope version {version} is not {_VERSION}")
    if len(data) != _HEAD.size + name_len:
        raise EnvelopeError(f"attachment is {len(data)} bytes, header says {_HEAD.size + name_len}")
    if not (math.isfinite(created_s) and math.isfinite(deliver_at_s)):
        raise EnvelopeError(f"non-finite times created={created_s} deliver_at={deliver_at_s}")
    if deliver_at_s < created_s:
        raise EnvelopeError(f"deliver_at_s {deliver_at_s} is before created_s {created_s}")
    try:
        publisher = data[_HEAD.size :].decode("utf-8")
    except UnicodeDecodeError as err:
        raise EnvelopeError(f"publisher name is not UTF-8: {err}") from None
    return Envelope(publisher, seq, created_s, deliver_at_s, key)
