"""The typed entry points: bytes of a UPER MessageFrame <-> Spat | MapData | Bsm."""

from __future__ import annotations

from rlrws.j2735.errors import EncodeError
from rlrws.j2735.frame import decode_raw, encode_raw
from rlrws.j2735.messages import Message
from rlrws.j2735.typed_codec import message_from_raw, message_to_raw


def decode_frame(data: bytes) -> Message:
    """Decode one MessageFrame. Raises DecodeError (UnsupportedMessage for other ids)."""
    raw = decode_raw(data)
    return message_from_raw(raw.type_name, raw.value)


def encode_frame(msg: Message) -> bytes:
    """Encode a typed message as a UPER MessageFrame. Raises EncodeError naming the field."""
    try:
        message_id, value = message_to_raw(msg)
    except EncodeError:
        raise
    except (TypeError, ValueError, AttributeError) as exc:
        raise EncodeError(type(msg).__name__, f"invalid object: {exc!r}") from exc
    return encode_raw(message_id, value)
