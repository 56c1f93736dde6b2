"""A packet capture's frames down to what may carry a J2735 frame: a WSMP frame or a UDP
datagram's payload; anything else is a skip of a named kind, for the import's report.

The file and the radio's own layers are read with dpkt (classic pcap and pcapng; radiotap,
with its FCS flags and field alignment, and the 802.11 header in its data, QoS and
four-address forms). The link types read:

- Ethernet (1), as a radio's or an RSU's capture port gives it: ethertype 0x88DC is WSMP
  (`hil.recordings.wsmp`), 0x0800/0x86DD IP (802.1Q tags skipped);
- Linux cooked (113) and raw IP (12, 101), as `tcpdump -i any` or a tunnel gives them;
- 802.11 (105) and radiotap + 802.11 (127), as a DSRC radio's monitor capture on the air
  gives them (802.11 OCB: data frames whose LLC/SNAP header, `AA AA 03 00 00 00`, carries
  the ethertype). A frame the radio flagged with a bad FCS, a management or control frame
  and a protected (encrypted) data frame carry no readable WSM and are skipped by kind. At
  link type 105 the frames are taken without an FCS (no radiotap header says otherwise).

IP is followed to UDP only: an IPv4 fragment (not reassembled) and IPv6 extension headers
are skipped by kind.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import dpkt

from hil.recordings.wsmp import ETHERTYPE_WSMP

ETHERNET, RAW_IP, RAW, IEEE802_11, LINUX_SLL, RADIOTAP = 1, 12, 101, 105, 113, 127
LINK_TYPES = {
    ETHERNET: "Ethernet",
    RAW_IP: "raw IP",
    RAW: "raw IP",
    IEEE802_11: "802.11",
    LINUX_SLL: "Linux cooked",
    RADIOTAP: "radiotap 802.11",
}
_ETHERTYPES = {0x0800: "IPv4", 0x86DD: "IPv6", 0x0806: "ARP", 0x88CC: "LLDP", 0x8899: "Realtek"}
_IP_PROTOCOLS = {1: "ICMP", 2: "IGMP", 6: "TCP", 58: "ICMPv6"}
_LLC_SNAP = b"\xaa\xaa\x03\x00\x00\x00"
_BAD_FCS = 0x40
"""Radiotap Flags: the frame failed its FCS check."""


class CaptureError(ValueError):
    """A file that is not a capture this module reads (names the file and why)."""


@dataclass(frozen=True, slots=True)
class Payload:
    """What may carry a frame: a WSMP frame (after the ethertype) or a UDP payload."""

    via: str
    """"WSMP" or "UDP"."""
    data: bytes
    udp_port: int | None = None
    """The datagram's destination port (UDP only)."""


@dataclass(frozen=True, slots=True)
class Skipped:
    """A captured frame that carries neither; `kind` says what it is."""

    kind: str


Captured = Payload | Skipped


def read_capture(path: Path) -> Iterator[tuple[int, float, Captured]]:
    """(packet number from 1, Unix time, what it carries) of each frame of `path`;
    CaptureError for a file that is no pcap or pcapng, or of a link type not read."""
    try:
        stream = path.open("rb")
    except OSError as err:
        raise CaptureError(f"cannot read {path}: {err.strerror}") from None
    with stream:
        try:
            reader = dpkt.pcap.UniversalReader(stream)
        except (ValueError, dpkt.UnpackError) as err:
            raise CaptureError(f"{path}: not a pcap or pcapng file ({err})") from None
        link = reader.datalink()
        if link not in LINK_TYPES:
            names = ", ".join(f"{n} ({name})" for n, name in sorted(LINK_TYPES.items()))
            raise CaptureError(f"{path}: link type {link} is not read (read: {names})")
        packets = iter(reader)
        n = 0
        while True:
            try:
                unix_s, frame = next(packets)
            except StopIteration:
                return
            except dpkt.UnpackError:
                yield n + 1, float("nan"), Skipped("record cut short at the end of the file")
                return
            n += 1
            yield n, float(unix_s), _link(link, bytes(frame))


def _link(link: int, frame: bytes) -> Captured:
    if link == ETHERNET:
        if len(frame) < 14:
            return Skipped("Ethernet frame cut short")
        ethertype, at = int.from_bytes(frame[12:14], "big"), 14
        while ethertype == 0x8100 and len(frame) >= at + 4:  # 802.1Q tags
            ethertype, at = int.from_bytes(frame[at + 2 : at + 4], "big"), at + 4
        return _by_ethertype(ethertype, frame[at:])
    if link == LINUX_SLL:
        if len(frame) < 16:
            return Skipped("Linux cooked frame cut short")
        return _by_ethertype(int.from_bytes(frame[14:16], "big"), frame[16:])
    if link in (RAW, RAW_IP):
        return _by_ethertype(0x0800 if frame[:1] and frame[0] >> 4 == 4 else 0x86DD, frame)
    return _ieee80211(link, frame)


def _ieee80211(link: int, frame: bytes) -> Captured:
    try:
        if link == RADIOTAP:
            radiotap = dpkt.radiotap.Radiotap(frame)
            if radiotap.flags_present and radiotap.flags.val & _BAD_FCS:
                return Skipped("802.11 frame with a bad FCS")
            wifi = radiotap.data
        else:
            wifi = dpkt.ieee80211.IEEE80211(frame)
    except (dpkt.UnpackError, IndexError, KeyError):
        return Skipped("802.11 frame that does not parse")
    if not isinstance(wifi, dpkt.ieee80211.IEEE80211) or wifi.type != dpkt.ieee80211.DATA_TYPE:
        return Skipped("802.11 management or control frame")
    if wifi.wep:
        return Skipped("802.11 protected (encrypted) data frame")
    body = bytes(wifi.data)
    if not body.startswith(_LLC_SNAP) or len(body) < 8:
        return Skipped("802.11 data frame without an LLC/SNAP header")
    return _by_ethertype(int.from_bytes(body[6:8], "big"), body[8:])


def _by_ethertype(ethertype: int, body: bytes) -> Captured:
    if ethertype == ETHERTYPE_WSMP:
        return Payload("WSMP", body)
    if ethertype == 0x0800:
        if len(body) < 20:
            return Skipped("IPv4 packet cut short")
        if int.from_bytes(body[6:8], "big") & 0x3FFF:  # more fragments, or an offset
            return Skipped("IPv4 fragment (not reassembled)")
        protocol, at = body[9], (body[0] & 0x0F) * 4
    elif ethertype == 0x86DD:
        if len(body) < 40:
            return Skipped("IPv6 packet cut short")
        protocol, at = body[6], 40
    else:
        name = _ETHERTYPES.get(ethertype)
        return Skipped(
            f"not WSMP or IP: ethertype 0x{ethertype:04X}" + (f" ({name})" if name else "")
        )
    if protocol != 17:
        name = _IP_PROTOCOLS.get(protocol)
        return Skipped(f"IP, not UDP: protocol {protocol}" + (f" ({name})" if name else ""))
    if len(body) < at + 8:
        return Skipped("UDP datagram cut short")
    port = int.from_bytes(body[at + 2 : at + 4], "big")
    length = int.from_bytes(body[at + 4 : at + 6], "big")
    return Payload("UDP", body[at + 8 : at + length], port)
