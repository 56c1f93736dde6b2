"""A capture written as a DSRC radio's capture port gives it: Ethernet frames of ethertype
0x88DC, each a WSMP (IEEE 1609.3-2016) WSM under its frame's PSID on channel 172, its data an
IEEE 1609.2 `Ieee1609Dot2Data` around a J2735 `MessageFrame`, at its arrival time.

What `hil.recordings.capture` reads back first of all; the writer of the example field
drive (`examples/field/make_field_log.py`) and of a field capture with a fault injected
(`examples/field/inject_fault.py`).
"""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path

import dpkt

from hil.recordings.wsmp import ETHERTYPE_WSMP, encode_wsmp
from rlrws.dot2.certificates import PSID_OF_MESSAGE_ID
from rlrws.dot2.secured import is_secured, wrap_unsecured
from rlrws.j2735.frame import peek_message_id

RADIO_MAC = bytes.fromhex("020000000001")
"""The capturing radio's address (locally administered); WSMs go to broadcast."""
CHANNEL = 172
"""DSRC channel 172, where SPaT and MAP are sent in US deployments."""


def write_wsmp_capture(path: Path, frames: Iterable[tuple[float, bytes]]) -> int:
    """A classic pcap (Ethernet) at `path` of `frames`, each (Unix arrival time, a
    MessageFrame bare or in IEEE 1609.2): a bare frame is wrapped as unsecuredData, a
    secured one kept; its PSID is its message's (`PSID_OF_MESSAGE_ID`, 0x20 BSM and 0x82
    SPaT/MAP). How many were written."""
    written = 0
    with path.open("wb") as stream:
        writer = dpkt.pcap.Writer(stream, linktype=dpkt.pcap.DLT_EN10MB)
        for unix_s, payload in frames:
            envelope = payload if is_secured(payload) else wrap_unsecured(payload)
            psid = PSID_OF_MESSAGE_ID[peek_message_id(payload) or 0]
            ether = b"\xff" * 6 + RADIO_MAC + ETHERTYPE_WSMP.to_bytes(2, "big")
            writer.writepkt(ether + encode_wsmp(psid, envelope, CHANNEL), ts=unix_s)
            written += 1
    return written
