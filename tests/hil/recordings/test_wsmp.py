"""IEEE 1609.3 WSMP headers (`hil.recordings.wsmp`), on bytes written out by hand from the
standard's layouts: 1609.3-2016 version 3 with and without its extension fields, 1609.3-2010
version 2, p-encoded PSIDs of every length, and the headers refused by name."""

from __future__ import annotations

import pytest

from hil.recordings.wsmp import WsmpError, encode_wsmp, p_encode, parse_wsmp

DATA = bytes(range(200))


@pytest.mark.parametrize(
    ("psid", "octets"),
    [
        (0x20, "20"),  # BSM
        (0x7F, "7f"),
        (0x80, "8000"),
        (0x82, "8002"),  # SPaT/MAP: 1609.12's "0x80-02"
        (0x4080, "c00000"),
        (0x204080, "e0000000"),
    ],
)
def test_psids_are_p_encoded_each_length_starting_where_the_shorter_ends(
    psid: int, octets: str
) -> None:
    assert p_encode(psid).hex() == octets
    wsm = parse_wsmp(bytes([0x03, 0x00]) + bytes.fromhex(octets) + b"\x02ab")
    assert (wsm.version, wsm.psid, wsm.data) == (3, psid, b"ab")


def test_a_version_3_header_with_its_n_header_extension_and_a_two_octet_length() -> None:
    header = bytes(
        [
            0x0B,  # subtype 0, option indicator, version 3
            0x03,  # three WAVE information elements
            *(15, 1, 172),  # channel number 172
            *(16, 1, 12),  # data rate 6 Mb/s
            *(4, 1, 0x9E),  # transmit power used
            0x00,  # TPID 0: a PSID, no T-header extension
            0x80,
            0x02,  # PSID 0x82
            0x80,
            len(DATA),  # WSM length 200: two octets, 0b10 and 14 bits
        ]
    )
    assert parse_wsmp(header + DATA + b"\xff\xff\xff\xff") == parse_wsmp(header + DATA)
    wsm = parse_wsmp(header + DATA)
    assert (wsm.version, wsm.psid, wsm.data) == (3, 0x82, DATA)
    assert parse_wsmp(encode_wsmp(0x82, DATA, channel=172)) == wsm


def test_a_t_header_extension_after_the_psid_is_skipped() -> None:
    frame = bytes([0x03, 0x01, 0x20, 0x01, 23, 1, 40, 0x03]) + b"abc"  # TPID 1, channel load
    assert parse_wsmp(frame).data == b"abc"


def test_a_version_2_header_of_1609_3_2010() -> None:
    frame = bytes([0x02, 0x80, 0x02, 15, 1, 172, 16, 1, 12, 4, 1, 20, 128, 0x00, 0x03]) + b"abc"
    wsm = parse_wsmp(frame)
    assert (wsm.version, wsm.psid, wsm.data) == (2, 0x82, b"abc")


@pytest.mark.parametrize(
    ("frame", "kind"),
    [
        (bytes([0x01, 0x20, 0x01, 0x00]), "WSMP version 1"),
        (bytes([0x13, 0x00, 0x20, 0x01, 0x00]), "WSMP subtype 1"),
        (bytes([0x03, 0x02, 0x00, 0x01, 0x00, 0x02, 0x01, 0x00]), "TPID 2"),
        (bytes([0x03, 0x00, 0xF0, 0, 0, 0, 0, 0x01, 0x00]), "more than four octets"),
        (bytes([0x03, 0x00, 0x20, 0x05, 0x00]), "shorter than its WSM length"),
        (bytes([0x03, 0x00, 0x20, 0xC0, 0x00]), "more than two octets"),
        (bytes([0x03, 0x00, 0x80]), "cut short"),
        (bytes([0x02, 0x20, 129, 0x00, 0x01, 0x00]), "element id 129"),
    ],
)
def test_headers_that_carry_no_readable_wsm_are_refused_by_name(frame: bytes, kind: str) -> None:
    with pytest.raises(WsmpError, match=kind):
        parse_wsmp(frame)
