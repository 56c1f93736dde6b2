"""Which intersection a SPaT or MAP frame is about, read from its first bits without decoding.

A receiver's backlog keeps only the latest SPaT and MAP of each intersection (two RSUs' SPaTs
waiting at once must not replace each other), and must decide that for a flood of frames at
the cost of a few bit reads, not of a decode (a MAP takes milliseconds). The first
intersection's IntersectionReferenceID sits after a few fixed-size or length-prefixed fields
of the UPER encoding (X.691 unaligned: every field in as many bits as its constraint needs):

    MessageFrame: ext bit, messageId (15 bits), value: length (8 or 16 bits), the message
    SPAT:    ext bit, 3 optional bits, [timeStamp 20], [name], intersections: count (5 bits),
             IntersectionState: ext bit, 6 optional bits, [name], id
    MapData: ext bit, 8 optional bits, [timeStamp 20], msgIssueRevision 7,
             [layerType: ext bit + 3], [layerID 7], intersections (optional): count (5 bits),
             IntersectionGeometry: ext bit, 5 optional bits, [name], id
    name (DescriptiveName, IA5String 1..63): length - 1 (6 bits), 7 bits a character
    id (IntersectionReferenceID): region present (1 bit), [region 16], id 16

`tests/rlrws/j2735/test_peek.py` checks this against the codec on frames with and without
every optional field before the id.
"""

from __future__ import annotations

from rlrws.j2735.messages import IntersectionRef
from rlrws.j2735.schema import MESSAGE_TYPES

_SPAT = next(i for i, name in MESSAGE_TYPES.items() if name == "SPAT")
_MAP = next(i for i, name in MESSAGE_TYPES.items() if name == "MapData")


class _Bits:
    """Reads big-endian bit fields from bytes; IndexError past the end."""

    def __init__(self, data: bytes, start_byte: int) -> None:
        self._data = data
        self._pos = 8 * start_byte

    def read(self, n: int) -> int:
        value = 0
        for _ in range(n):
            byte = self._data[self._pos >> 3]
            value = value << 1 | (byte >> (7 - (self._pos & 7))) & 1
            self._pos += 1
        return value

    def skip(self, n: int) -> None:
        self._pos += n

    def skip_name(self) -> None:
        self.skip(7 * (self.read(6) + 1))

    def reference(self) -> IntersectionRef:
        region = self.read(16) if self.read(1) else None
        return IntersectionRef(region, self.read(16))


def _message_start(data: bytes) -> int | None:
    """The byte where the MessageFrame's inner message starts (after its length)."""
    if len(data) < 3:
        return None
    if data[2] & 0x80 == 0:
        return 3
    if data[2] & 0xC0 == 0x80:
        return 4
    return None  # a fragmented length: more than 16 kB, no J2735 frame is that long


def _spat(bits: _Bits) -> tuple[int, IntersectionRef]:
    bits.skip(1)  # extension bit
    has_time, has_name = bits.read(1), bits.read(1)
    bits.skip(1)  # regional
    if has_time:
        bits.skip(20)
    if has_name:
        bits.skip_name()
    count = bits.read(5) + 1
    bits.skip(1)  # IntersectionState's extension bit
    has_name = bits.read(1)
    bits.skip(5)  # moy, timeStamp, enabledLanes, maneuverAssistList, regional
    if has_name:
        bits.skip_name()
    return count, bits.reference()


def _map(bits: _Bits) -> tuple[int, IntersectionRef] | None:
    bits.skip(1)  # extension bit
    has_time, has_layer_type, has_layer_id, has_intersections = (bits.read(1) for _ in range(4))
    bits.skip(4)  # roadSegments, dataParameters, restrictionList, regional
    if not has_intersections:
        return None
    if has_time:
        bits.skip(20)
    bits.skip(7)  # msgIssueRevision
    if has_layer_type:
        bits.skip(4)  # extension bit (an extension value is not in this module) + 3 bits
    if has_layer_id:
        bits.skip(7)
    count = bits.read(5) + 1
    bits.skip(1)  # IntersectionGeometry's extension bit
    has_name = bits.read(1)
    bits.skip(4)  # laneWidth, speedLimits, preemptPriorityData, regional
    if has_name:
        bits.skip_name()
    return count, bits.reference()


def peek_intersection(data: bytes) -> tuple[int, IntersectionRef] | None:
    """(number of intersections, the first one's reference) of a SPaT or MAP frame; None for
    any other message, a MAP without intersections or bytes too short to hold them. Says
    nothing about whether the rest decodes."""
    if len(data) < 2:
        return None
    message_id = (data[0] & 0x7F) << 8 | data[1]
    start = _message_start(data) if message_id in (_SPAT, _MAP) else None
    if start is None:
        return None
    bits = _Bits(data, start)
    try:
        return _spat(bits) if message_id == _SPAT else _map(bits)
    except IndexError:
        return None
