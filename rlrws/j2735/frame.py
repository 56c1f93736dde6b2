"""MessageFrame level: bytes <-> (messageId, asn1tools value of the message it carries).

The frame is decoded first; its value (an open type: the inner message's own encoding) is
then decoded with the type the messageId names. A frame inside an IEEE 1609.2 envelope
(Ieee1609Dot2Data, unsecured or signed) is taken out of it first, unverified: checking a
signature is the receiver's business (`rlrws.dot2.verify`). Bytes after the frame (the rest
of an envelope a capture was cut from, padding) are ignored, as the standard's decoders do.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from rlrws.dot2.schema import Dot2Error
from rlrws.dot2.secured import is_secured, peek_frame, unwrap
from rlrws.j2735.errors import DecodeError, EncodeError, UnsupportedMessage
from rlrws.j2735.schema import (
    MAX_FRAME_BYTES,
    MESSAGE_TYPES,
    OTHER_MESSAGE_NAMES,
    decode_type,
    encode_type,
)


@dataclass(frozen=True, slots=True)
class RawMessage:
    """One decoded MessageFrame: its id, the ASN.1 type of its value, the value itself."""

    message_id: int
    type_name: str
    value: Any


def peek_message_id(data: bytes) -> int | None:
    """The messageId of a MessageFrame without decoding it (it sits in the first two bytes,
    after the extension bit; in an IEEE 1609.2 envelope, those of the frame it carries, see
    `rlrws.dot2.secured.peek_frame`); None for fewer than two bytes. Says nothing about the
    rest."""
    data = peek_frame(data)
    return ((data[0] & 0x7F) << 8 | data[1]) if len(data) >= 2 else None


def split_frame(data: bytes) -> tuple[int, bytes]:
    """Check the size and decode the MessageFrame: (messageId, encoded inner message)."""
    if not isinstance(data, bytes | bytearray | memoryview):
        raise DecodeError("MessageFrame", f"expected bytes, got {type(data).__name__}")
    if len(data) == 0:
        raise DecodeError("MessageFrame", "empty payload")
    if len(data) > MAX_FRAME_BYTES:
        raise DecodeError(
            "MessageFrame", f"payload of {len(data)} bytes exceeds {MAX_FRAME_BYTES} bytes"
        )
    if is_secured(data):
        try:
            data = unwrap(bytes(data))
        except Dot2Error as exc:
            raise DecodeError("Ieee1609Dot2Data", exc.reason) from exc
    try:
        frame = decode_type("MessageFrame", bytes(data))
    except DecodeError as exc:
        # name the message in the error even when the frame around it is cut short
        peeked = peek_message_id(bytes(data))
        name = None
        if peeked is not None:
            name = MESSAGE_TYPES.get(peeked) or OTHER_MESSAGE_NAMES.get(peeked)
        if name is None:
            raise
        raise DecodeError(
            name, f"bad MessageFrame (messageId {peeked}): {exc.reason}", exc.field
        ) from exc
    return frame["messageId"], frame["value"]


def decode_raw(data: bytes) -> RawMessage:
    """Decode a frame of a supported type; UnsupportedMessage for any other messageId."""
    message_id, inner = split_frame(data)
    type_name = MESSAGE_TYPES.get(message_id)
    if type_name is None:
        raise UnsupportedMessage(message_id, OTHER_MESSAGE_NAMES.get(message_id))
    return RawMessage(message_id, type_name, decode_type(type_name, inner))


def encode_raw(message_id: int, value: Any) -> bytes:
    """Encode a supported message's asn1tools value into a complete MessageFrame."""
    type_name = MESSAGE_TYPES.get(message_id)
    if type_name is None:
        raise EncodeError("MessageFrame.messageId", f"{message_id} is not a supported message")
    inner = encode_type(type_name, value)
    return encode_type("MessageFrame", {"messageId": message_id, "value": inner})
