"""IEEE 1609.3 WAVE Short Messages: the header a DSRC radio puts before a WSM's data.

A WSMP frame (ethertype 0x88DC, over Ethernet from a radio's capture port or in 802.11
LLC/SNAP over the air) carries one WSM whose data, for J2735 services, is an IEEE 1609.2
`Ieee1609Dot2Data` around a `MessageFrame`. No maintained Python library reads WSMP (packet
libraries stop at the ethertype; Wireshark's dissector is C), so the header is read here,
clause by clause, in the two layouts deployed radios send:

- 1609.3-2016 (WSMP version 3), 8.3: the WSMP-N-Header is one octet of subtype (4 bits),
  option indicator (1 bit) and version (3 bits); with the option indicator set, a WAVE
  Information Element Extension (a count, then that many elements: element id, length,
  contents; 8.3.4: channel number, data rate, transmit power used, channel load); then the
  TPID octet. The WSMP-T-Header is the address info (TPID 0 and 1: the PSID, p-encoded),
  for TPID 1 its own WAVE Information Element Extension, then the WSM length; the WSM data
  follows. Counts and lengths use the variable-length encoding of 8.1.3: one octet for
  0..127 (`0b0xxxxxxx`), two for 128..16383 (`0b10` and 14 bits).
- 1609.3-2010 (WSMP version 2), 8.3.2: the version octet, the PSID (p-encoded), optional
  WAVE elements (channel number 15, data rate 16, transmit power used 4: element id, length
  octet, contents), the WAVE element id 128 (WSMP), a two-octet WSM length, the data.

A PSID is p-encoded (IEEE 1609.12, as in 1609.2 certificates): the leading one bits of the
first octet say how many octets follow it (0: one octet, 10: two, 110: three, 1110: four),
and each length starts where the shorter one ends, so PSID 0x82 (SPaT/MAP) is `80 02` and
0x20 (BSM) is `20`. Subtypes other than 0 (null networking), and TPIDs that carry ITS port
numbers instead of a PSID, are refused by name: they carry no PSID to judge the WSM by.
"""

from __future__ import annotations

from dataclasses import dataclass

ETHERTYPE_WSMP = 0x88DC
"""IEEE 1609.3's ethertype (IEEE registry): WSMP over Ethernet or 802.11 LLC/SNAP."""
WSMP_ELEMENT_ID = 128
"""1609.3-2010: the WAVE element id that ends the header of a plain WSM."""
_P_OFFSETS = (0, 0x80, 0x4080, 0x204080)
"""Where the PSIDs of 1, 2, 3 and 4 p-encoded octets start."""


class WsmpError(ValueError):
    """A WSMP header that cannot be read; `kind` is the short reason a capture report counts."""

    def __init__(self, kind: str) -> None:
        super().__init__(kind)
        self.kind = kind


@dataclass(frozen=True, slots=True)
class Wsm:
    """One WAVE Short Message: its WSMP version, PSID and data."""

    version: int
    psid: int
    data: bytes


def _take(data: bytes, at: int, n: int) -> bytes:
    if at + n > len(data):
        raise WsmpError("WSMP header cut short")
    return data[at : at + n]


def _count(data: bytes, at: int) -> tuple[int, int]:
    """(value, offset after it) of a 1609.3-2016 8.1.3 length or count field."""
    first = _take(data, at, 1)[0]
    if first < 0x80:
        return first, at + 1
    if first & 0xC0 != 0x80:
        raise WsmpError("WSMP length or count of more than two octets")
    return int.from_bytes(_take(data, at, 2), "big") & 0x3FFF, at + 2


def _psid(data: bytes, at: int) -> tuple[int, int]:
    """(PSID, offset after it) of a p-encoded PSID."""
    first = _take(data, at, 1)[0]
    n = next((k for k in range(4) if not first & (0x80 >> k)), None)
    if n is None:
        raise WsmpError("WSMP PSID of more than four octets")
    raw = int.from_bytes(_take(data, at, n + 1), "big") & ((1 << (7 * (n + 1))) - 1)
    return raw + _P_OFFSETS[n], at + n + 1


def p_encode(psid: int) -> bytes:
    """`psid` p-encoded (the inverse of the reading above)."""
    for n, start in enumerate(_P_OFFSETS):
        value = psid - start
        if 0 <= value < 1 << (7 * (n + 1)):
            prefix = (0xFF00 >> n) & 0xFF  # n leading one bits, then a zero
            return (value | prefix << (8 * n)).to_bytes(n + 1, "big")
    raise ValueError(f"PSID {psid:#x} is beyond the four-octet p-encoding")


def _extension(data: bytes, at: int) -> int:
    """The offset after a WAVE Information Element Extension (count, then elements)."""
    count, at = _count(data, at)
    for _ in range(count):
        _take(data, at, 1)  # element id
        length, at = _count(data, at + 1)
        at += len(_take(data, at, length))
    return at


def parse_wsmp(data: bytes) -> Wsm:
    """The WSM of a WSMP frame (the bytes after the ethertype); WsmpError naming why not."""
    head = _take(data, 0, 1)[0]
    if head == 2:
        return _parse_v2(data)
    if head & 0x07 != 3:
        raise WsmpError(f"WSMP version {head & 0x07} (1609.3 defines 2 and 3)")
    if head >> 4:
        raise WsmpError(f"WSMP subtype {head >> 4} (not null networking)")
    at = _extension(data, 1) if head & 0x08 else 1
    tpid = _take(data, at, 1)[0]
    if tpid not in (0, 1):
        raise WsmpError(f"WSMP with TPID {tpid} (no PSID in its address info)")
    psid, at = _psid(data, at + 1)
    if tpid == 1:
        at = _extension(data, at)
    length, at = _count(data, at)
    return Wsm(3, psid, _data(data, at, length))


def _parse_v2(data: bytes) -> Wsm:
    psid, at = _psid(data, 1)
    for _ in range(8):  # at most the three optional elements, and a few unknown ones
        element = _take(data, at, 1)[0]
        if element >= WSMP_ELEMENT_ID:
            break
        at += 2 + _take(data, at + 1, 1)[0]
    else:
        raise WsmpError("WSMP version 2 without its WAVE element id 128")
    if element != WSMP_ELEMENT_ID:
        raise WsmpError(f"WSMP version 2 with WAVE element id {element} (not 128, WSMP)")
    length = int.from_bytes(_take(data, at + 1, 2), "big")
    return Wsm(2, psid, _data(data, at + 3, length))


def _data(data: bytes, at: int, length: int) -> bytes:
    if at + length > len(data):
        raise WsmpError("WSM data shorter than its WSM length")
    return data[at : at + length]


def _count_octets(value: int) -> bytes:
    if value < 0x80:
        return bytes([value])
    if value < 0x4000:
        return (0x8000 | value).to_bytes(2, "big")
    raise ValueError(f"{value} is beyond a two-octet WSMP length")


def encode_wsmp(psid: int, data: bytes, channel: int | None = None) -> bytes:
    """A 1609.3-2016 WSMP frame (version 3, null networking, TPID 0) of `data` under
    `psid`; with `channel`, the N-Header carries its channel number element (8.3.4.2), as a
    radio's transmit side adds it. For writing captures (`examples/field`, the tests)."""
    extension = b""
    if channel is not None:
        extension = b"\x01" + bytes([15, 1, channel])  # count 1: channel number
    head = 0x03 | (0x08 if extension else 0)
    return bytes([head]) + extension + b"\x00" + p_encode(psid) + _count_octets(len(data)) + data
