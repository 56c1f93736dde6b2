"""The codec's two error types: what callers catch instead of any library's exceptions.

A receiver must survive any byte string off the air, so every decoding failure, whatever its
cause inside asn1tools or the typed conversion, surfaces as one `DecodeError` naming the
message type and the reason; encoding failures surface as `EncodeError` naming the field.
"""

from __future__ import annotations


class DecodeError(Exception):
    """A frame could not be decoded. `message_type` is e.g. "SPAT", or "MessageFrame";
    `field` is the dotted path of the member that is bad or unsupported where the decoder
    knows it (e.g. "MapData.intersections.laneSet.nodeList.nodes.delta.node-XY5.y"), else the
    message type."""

    def __init__(self, message_type: str, reason: str, field: str | None = None) -> None:
        super().__init__(f"{message_type}: {reason}")
        self.message_type = message_type
        self.reason = reason
        self.field = field or message_type


class UnsupportedMessage(DecodeError):
    """A well-formed MessageFrame whose messageId this codec does not decode."""

    def __init__(self, message_id: int, name: str | None) -> None:
        label = f"messageId {message_id}" + (f" ({name})" if name else "")
        super().__init__("MessageFrame", f"unsupported message: {label}")
        self.message_id = message_id
        self.name = name


class EncodeError(Exception):
    """An object could not be encoded. `field` names the offending member (dotted path)."""

    def __init__(self, field: str, reason: str) -> None:
        super().__init__(f"{field}: {reason}")
        self.field = field
        self.reason = reason
