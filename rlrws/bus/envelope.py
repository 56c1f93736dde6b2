"""The envelope every sample carries in its Zenoh attachment.

Layout (little endian, 29 bytes + name): magic `RW`, version u8, seq u64, created_s f64,
deliver_at_s f64, name length u16, publisher name UTF-8. Binary so that a 10 Hz SPaT does not
pay a JSON parse per hop; the key is not in it because Zenoh carries the key.

A batch (version 2) carries several messages of one publisher on one key in one sample: a
lockstep node puts what a grant produced on a key that way (`rlrws.bus.node`), so the hub
routes, and every receiver takes from Zenoh, one sample where there were many. Its attachment
(7 bytes + name + 28 per message): `RW`, version 2, message count u16, name length u16,
publisher name, then per message seq u64, created_s f64, deliver_at_s f64, payload length
u32; the sample's payload is the messages' payloads one after the other. `decode_sample`
turns either kind into the same messages, each with its own envelope, in the order they were
put; a batch with any defect is refused whole.
"""

from __future__ import annotations

import math
import struct
from collections.abc import Sequence
from dataclasses import dataclass

_MAGIC = b"RW"
_VERSION = 1
_BATCH_VERSION = 2
_HEAD = struct.Struct("<2sBQddH")
_BATCH_HEAD = struct.Struct("<2sBHH")
_BATCH_ITEM = struct.Struct("<QddI")
MAX_NAME_BYTES = 256
MAX_BATCH_MESSAGES = 0xFFFF
"""The most messages one batch holds (its count is a u16)."""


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

    def arrived_at(self, t_s: float) -> Envelope:
        """This envelope as it arrived at `t_s` (`dataclasses.replace` costs a few times as
        much, and a lockstep node makes one per message it runs)."""
        return Envelope(self.publisher, self.seq, self.created_s, self.deliver_at_s, self.key, t_s)


def encode(envelope: Envelope) -> bytes:
    """Serialise an envelope into attachment bytes."""
    name = _name_bytes(envelope.publisher)
    head = _HEAD.pack(
        _MAGIC, _VERSION, envelope.seq, envelope.created_s, envelope.deliver_at_s, len(name)
    )
    return head + name


def _name_bytes(publisher: str) -> bytes:
    name = publisher.encode("utf-8")
    if len(name) > MAX_NAME_BYTES:
        raise EnvelopeError(f"publisher name longer than {MAX_NAME_BYTES} bytes")
    return name


def batch_attachment_bytes(publisher: str, count: int) -> int:
    """The size of a batch's attachment: what a sender adds to the payloads it batches."""
    return _BATCH_HEAD.size + len(publisher.encode("utf-8")) + count * _BATCH_ITEM.size


def encode_batch(envelopes: Sequence[Envelope], payloads: Sequence[bytes]) -> tuple[bytes, bytes]:
    """The (attachment, payload) of one sample carrying `payloads` with their `envelopes`,
    in that order: one publisher's messages on one key (ValueError otherwise)."""
    if not 1 <= len(envelopes) <= MAX_BATCH_MESSAGES or len(envelopes) != len(payloads):
        raise ValueError(
            f"a batch holds 1 to {MAX_BATCH_MESSAGES} messages, each with its envelope "
            f"(got {len(envelopes)} envelopes, {len(payloads)} payloads)"
        )
    publisher = envelopes[0].publisher
    if any(e.publisher != publisher for e in envelopes):
        raise ValueError(f"a batch is one publisher's: {sorted({e.publisher for e in envelopes})}")
    name = _name_bytes(publisher)
    parts = [_BATCH_HEAD.pack(_MAGIC, _BATCH_VERSION, len(envelopes), len(name)), name]
    parts += [
        _BATCH_ITEM.pack(e.seq, e.created_s, e.deliver_at_s, len(p))
        for e, p in zip(envelopes, payloads, strict=True)
    ]
    return b"".join(parts), b"".join(payloads)


def decode_sample(
    attachment: bytes | None, payload: bytes, key: str = "", arrived_s: float | None = None
) -> list[tuple[Envelope, bytes]]:
    """The messages of one sample, each (envelope with `key` and `arrived_s`, payload), in the
    order they were put: one for a single envelope, all of a batch's. EnvelopeError naming the
    defect, and no message at all, for anything malformed."""
    if attachment is not None and attachment[2:3] == bytes((_BATCH_VERSION,)):
        return _decode_batch(attachment, payload, key, arrived_s)
    return [(decode(attachment, key, arrived_s), payload)]


def _decode_batch(
    data: bytes, payload: bytes, key: str, arrived_s: float | None
) -> list[tuple[Envelope, bytes]]:
    if len(data) < _BATCH_HEAD.size:
        raise EnvelopeError(
            f"batch attachment of {len(data)} bytes is shorter than {_BATCH_HEAD.size}"
        )
    magic, _version, count, name_len = _BATCH_HEAD.unpack_from(data)
    if magic != _MAGIC:
        raise EnvelopeError(f"attachment magic {magic!r} is not {_MAGIC!r}")
    if count == 0:
        raise EnvelopeError("batch of no messages")
    items_at = _BATCH_HEAD.size + name_len
    if len(data) != items_at + count * _BATCH_ITEM.size:
        raise EnvelopeError(
            f"batch attachment is {len(data)} bytes, its header says "
            f"{items_at + count * _BATCH_ITEM.size} ({count} messages)"
        )
    try:
        publisher = data[_BATCH_HEAD.size : items_at].decode("utf-8")
    except UnicodeDecodeError as err:
        raise EnvelopeError(f"publisher name is not UTF-8: {err}") from None
    out: list[tuple[Envelope, bytes]] = []
    at = 0
    for seq, created_s, deliver_at_s, size in _BATCH_ITEM.iter_unpack(memoryview(data)[items_at:]):
        if not (math.isfinite(created_s) and math.isfinite(deliver_at_s)):
            raise EnvelopeError(
                f"batch message {len(out)}: non-finite times created={created_s} "
                f"deliver_at={deliver_at_s}"
            )
        if deliver_at_s < created_s:
            raise EnvelopeError(
                f"batch message {len(out)}: deliver_at_s {deliver_at_s} is before created_s "
                f"{created_s}"
            )
        end = at + size
        out.append(
            (Envelope(publisher, seq, created_s, deliver_at_s, key, arrived_s), payload[at:end])
        )
        at = end
    if at != len(payload):
        raise EnvelopeError(f"batch payload is {len(payload)} bytes, its {count} messages say {at}")
    return out


def decode(data: bytes | None, key: str = "", arrived_s: float | None = None) -> Envelope:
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
    return Envelope(publisher, seq, created_s, deliver_at_s, key, arrived_s)
