"""The IEEE 1609.2 wrapping deployed RSUs put around a J2735 `MessageFrame` they forward.

`Ieee1609Dot2Data` (COER, protocol version 3) carries either unsecuredData (the frame's
octets) or signedData whose payload carries, again, an `Ieee1609Dot2Data`. Unwrapping takes
the frame out; the signature is not verified here (a warner in the field checks it in its
security layer, which the rig does not test).
"""

from __future__ import annotations


def _coer_length(data: bytes, at: int) -> tuple[int, int]:
    """(length, offset after it) of a COER length determinant at `at`."""
    first = data[at]
    if first < 0x80:
        return first, at + 1
    n = first & 0x7F
    if n == 0 or at + 1 + n > len(data):
        raise ValueError("bad COER length")
    return int.from_bytes(data[at + 1 : at + 1 + n], "big"), at + 1 + n


def unwrap_1609dot2(data: bytes) -> bytes | None:
    """The payload of an `Ieee1609Dot2Data`: its unsecuredData, or the data of its
    signedData's payload (unwrapped again); None if `data` is not one of those."""
    try:
        if len(data) < 3 or data[0] != 3:
            return None
        if data[1] == 0x80:  # unsecuredData: Opaque
            length, at = _coer_length(data, 2)
            body = data[at : at + length]
            return body if len(body) == length else None
        if data[1] == 0x81:  # signedData: hashId, then tbsData.payload's presence bitmap
            if not data[3] & 0x40:  # no `data`: only a hash of data sent elsewhere
                return None
            return unwrap_1609dot2(data[4:])
    except (IndexError, ValueError):
        return None
    return None
