"""Field logs into a replayable recording (`hil.recordings.field_import`): CAN logs made by
python-can's own writers, J2735 hex lines (the rig's frames and the public interop samples),
NMEA, captures of WSMP (over Ethernet, written here byte by byte; in 802.11 OCB, written by
scapy) and of UDP, with the report of what they skipped; the recording replays into a
warner."""

from __future__ import annotations

import json
import struct
import sys
from collections.abc import Callable
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import can
import pytest
from mcap.reader import make_reader
from support.j2735_testdata import INTEROP_DIR, needs_interop

from hil.cli.main import main
from hil.recordings.field_import import (
    FieldLogError,
    read_can_log,
    read_j2735_hex,
    read_nmea,
    read_pcap,
)
from hil.recordings.warner_replay import REPLAY_JSON, read_recording
from rlrws.bus.can_zenoh import decode_can_frame
from rlrws.dot2.certificates import PSID_SPAT_MAP
from rlrws.dot2.pki import generate, load_signer
from rlrws.dot2.secured import wrap_unsecured
from rlrws.j2735.codec import decode_frame, encode_frame
from rlrws.j2735.examples import four_leg_map, rig_bsm, rig_spat

T0 = 1781533800.0  # 2026-06-15T14:30:00Z
FRAMES = [
    can.Message(
        timestamp=T0 + 0.02 * k,
        arbitration_id=0x100,
        data=bytes([k, 0, 0, 0, 0, 0, 0, 0]),
        is_extended_id=False,
    )
    for k in range(5)
]


@pytest.mark.parametrize(
    ("suffix", "writer"),
    [
        (".asc", can.ASCWriter),
        (".blf", can.BLFWriter),
        (".log", can.CanutilsLogWriter),
        (".trc", can.TRCWriter),
    ],
)
def test_can_logs_of_python_cans_own_writers_are_read_frame_for_frame(
    tmp_path: Path, suffix: str, writer: type
) -> None:
    path = tmp_path / f"drive{suffix}"
    with writer(str(path)) as out:
        for msg in FRAMES:
            out.on_message_received(msg)
    items = read_can_log(path)
    assert [i.key for i in items] == ["can/vehicle"] * 5
    decoded = [decode_can_frame(i.payload) for i in items]
    assert [m.arbitration_id for m in decoded] == [0x100] * 5
    assert [bytes(m.data)[0] for m in decoded] == list(range(5))
    assert [i.unix_s for i in items] == pytest.approx([m.timestamp for m in FRAMES], abs=1e-3)


def _nmea(body: str) -> str:
    check = 0
    for ch in body:
        check ^= ord(ch)
    return f"${body}*{check:02X}"


def test_nmea_rmc_fixes_become_the_egos_gnss_bsms(tmp_path: Path) -> None:
    path = tmp_path / "gps.nmea"
    path.write_text(
        "\n".join(
            [
                _nmea("GPGGA,143000.00,4444.4059,N,09323.9209,W,1,08,0.9,270.0,M,,,,"),
                _nmea("GPRMC,143000.00,A,4444.4059,N,09323.9209,W,48.0,90.0,150626,,,A"),
                _nmea("GPRMC,143000.50,V,,,,,,,150626,,,N"),  # no fix: nothing sent
            ]
        )
        + "\n"
    )
    (item,) = read_nmea(path)
    assert item.key == "obu/gnss" and item.unix_s == pytest.approx(T0)
    core = decode_frame(item.payload).core
    assert core.lat_deg == pytest.approx(44 + 44.4059 / 60, abs=1e-7)
    assert core.lon_deg == pytest.approx(-(93 + 23.9209 / 60), abs=1e-7)
    assert core.speed_mps == pytest.approx(48.0 * 1852 / 3600, abs=0.02)
    assert core.heading_deg == pytest.approx(90.0, abs=0.0125)
    path.write_text(
        _nmea("GPRMC,143000.00,A,4444.4059,N,09323.9209,W,48.0,90.0,150626,,,A")[:-1] + "0\n"
    )
    with pytest.raises(FieldLogError, match="gps.nmea:1: NMEA checksum"):
        read_nmea(path)


def test_hex_lines_are_frames_with_their_times_and_junk_is_refused(tmp_path: Path) -> None:
    frame = encode_frame(rig_spat(datetime(2026, 6, 15, 14, 30, tzinfo=UTC)))
    path = tmp_path / "v2x.hex"
    path.write_text(f"# rsu forward\n{T0 + 0.1} {frame.hex()}\n{T0 + 0.2},{frame.hex()}\n")
    items = read_j2735_hex(path)
    assert [(i.unix_s, i.key, i.payload) for i in items] == [
        (T0 + 0.1, "obu/v2x", frame),
        (T0 + 0.2, "obu/v2x", frame),
    ]
    path.write_text(f"{T0} 0313ffff\n")
    with pytest.raises(FieldLogError, match="v2x.hex:1: not a J2735 MessageFrame"):
        read_j2735_hex(path)
    path.write_text(f"{frame.hex()}\n")
    with pytest.raises(FieldLogError, match="UNIX_TIME HEX"):
        read_j2735_hex(path)


@needs_interop
def test_the_public_spat_samples_import(tmp_path: Path) -> None:
    samples = sorted((INTEROP_DIR / "samples").glob("SPAT_*.hex"))
    lines = [f"{T0 + k * 0.1:.1f} {p.read_text().strip()}" for k, p in enumerate(samples)]
    path = tmp_path / "spat.hex"
    path.write_text("\n".join(lines) + "\n")
    assert len(read_j2735_hex(path)) == len(samples)


def test_an_imported_drive_is_a_recording_that_replays(tmp_path: Path) -> None:
    frame = encode_frame(rig_spat(datetime(2026, 6, 15, 14, 30, tzinfo=UTC)))
    hexes = tmp_path / "v2x.hex"
    hexes.write_text("".join(f"{T0 + 0.1 * k:.1f} {frame.hex()}\n" for k in range(1, 4)))
    log = tmp_path / "vehicle.log"
    with can.CanutilsLogWriter(str(log)) as out:
        for msg in FRAMES:
            out.on_message_received(msg)
    drive = tmp_path / "drive.mcap"
    argv = ["import", "--j2735", str(hexes), "--can", str(log), "--out", str(drive)]
    assert main([*argv, "--utc-epoch", "2026-06-15T14:30:00Z"]) == 0
    rec = read_recording(drive)
    assert [k for _t, k, _p in rec.inputs].count("obu/v2x") == 3
    assert rec.inputs[0][0] == pytest.approx(0.0) and rec.time_mode == "realtime"
    with drive.open("rb") as stream:
        topics = {c.topic for c in make_reader(stream).get_summary().channels.values()}
    assert {"/import/obu/v2x", "/import/can/vehicle"} <= topics  # decoded views added


def test_the_cli_names_a_bad_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bad = tmp_path / "x.hex"
    bad.write_text("zz\n")
    assert main(["import", "--j2735", str(bad), "--out", str(tmp_path / "d.mcap")]) == 2
    assert "x.hex:1" in capsys.readouterr().err
    assert not (tmp_path / "d.mcap").exists()


@pytest.mark.hil
def test_an_imported_drive_replays_into_a_warner(tmp_path: Path) -> None:
    example = Path(__file__).resolve().parents[3] / "examples" / "zenoh_warner" / "warner.py"
    frame = encode_frame(rig_spat(datetime(2026, 6, 15, 14, 30, tzinfo=UTC)))
    hexes = tmp_path / "v2x.hex"
    hexes.write_text("".join(f"{T0 + 0.1 * k:.1f} {frame.hex()}\n" for k in range(1, 30)))
    drive = tmp_path / "drive.mcap"
    assert main(["import", "--j2735", str(hexes), "--out", str(drive)]) == 0
    geometry = {
        "ingress": [
            {"nodes_latlon": [[42.0, -83.0], [41.999, -83.0]], "signal_group": 2, "width_m": 3.2}
        ]
    }
    (tmp_path / "geometry.json").write_text(json.dumps(geometry))
    command = f"{sys.executable} {example} --geometry {tmp_path / 'geometry.json'}"
    out = tmp_path / "replay"
    assert main(["replay", str(drive), "--warner-cmd", command, "--out", str(out)]) == 0
    body = json.loads((out / REPLAY_JSON).read_text())
    assert body["recorded_decisions"] == 0 and body["replayed_decisions"] >= 5


SPAT = encode_frame(rig_spat(datetime(2026, 6, 15, 14, 30, tzinfo=UTC)))
MAP = encode_frame(four_leg_map())


@pytest.fixture(scope="module")
def sign(tmp_path_factory: pytest.TempPathFactory) -> Callable[[bytes], bytes]:
    """IEEE 1609.2 signedData of a frame, as an RSU of the rig's test PKI signs it."""
    pki = tmp_path_factory.mktemp("pki")
    generate(pki, datetime(2026, 6, 15, 13, tzinfo=UTC), 3)
    signer = load_signer(pki / "rsu.cert", pki / "rsu.key", 1.0)
    return lambda frame: signer.sign(
        frame, PSID_SPAT_MAP, datetime(2026, 6, 15, 14, 30, tzinfo=UTC), T0
    )


def _pcap(link: int, frames: list[bytes]) -> bytes:
    """A classic pcap (microseconds, little-endian) of `frames`, 0.1 s apart from T0."""
    out = [struct.pack("<IHHiIII", 0xA1B2C3D4, 2, 4, 0, 0, 65535, link)]
    for k, frame in enumerate(frames):
        t_us = round((T0 + 0.1 * k) * 1e6)
        out.append(struct.pack("<IIII", t_us // 10**6, t_us % 10**6, len(frame), len(frame)))
        out.append(frame)
    return b"".join(out)


def _ether(ethertype: int, body: bytes) -> bytes:
    return b"\xff" * 6 + b"\x02\x00\x00\x00\x00\x01" + ethertype.to_bytes(2, "big") + body


def _wsmp(psid_octets: bytes, data: bytes) -> bytes:
    """A 1609.3-2016 WSMP frame written out by hand: version 3 with a channel number in its
    N-Header extension, TPID 0, the p-encoded PSID, a one- or two-octet length."""
    length = bytes([len(data)]) if len(data) < 128 else (0x8000 | len(data)).to_bytes(2, "big")
    return bytes([0x0B, 0x01, 15, 1, 172, 0x00]) + psid_octets + length + data


def test_a_capture_of_wsmp_over_ethernet_imports_its_frames_and_reports_the_rest(
    tmp_path: Path, sign: Callable[[bytes], bytes]
) -> None:
    tcp = bytes([0x45, 0, 0, 40, 0, 0, 0x40, 0, 64, 6, 0, 0]) + bytes(28)
    frames = [
        _ether(0x88DC, _wsmp(b"\x80\x02", sign(SPAT))),  # signed SPaT under 0x82
        _ether(0x88DC, _wsmp(b"\x80\x02", wrap_unsecured(MAP))),  # unsecured MAP
        _ether(0x88DC, _wsmp(b"\x80\x02", SPAT)),  # a bare frame
        _ether(0x0806, bytes(28)),  # ARP
        _ether(0x0800, tcp),
        _ether(0x0800, tcp),
        _ether(0x88DC, _wsmp(b"\x80\x07", MAP)),  # PSID 0x87
        _ether(0x88DC, _wsmp(b"\x80\x02", b"\x03\x80\x05ab")),  # 1609.2 cut short
        _ether(0x88DC, b"\x13\x00\x20\x01\x00"),  # subtype 1
    ]
    path = tmp_path / "radio.pcap"
    path.write_bytes(_pcap(1, frames))
    capture = read_pcap(path)
    assert [i.payload for i in capture.items] == [SPAT, MAP, SPAT]
    assert [i.unix_s for i in capture.items] == pytest.approx([T0, T0 + 0.1, T0 + 0.2])
    assert {i.key for i in capture.items} == {"obu/v2x"}
    assert dict(capture.skipped.counts) == {
        "not WSMP or IP: ethertype 0x0806 (ARP)": 1,
        "IP, not UDP: protocol 6 (TCP)": 2,
        "WSMP with PSID 0x87 (not 0x20, 0x82: see --psid)": 1,
        "WSMP payload that is no J2735 MessageFrame": 1,
        "WSMP subtype 1 (not null networking)": 1,
    }
    report = str(capture.skipped)
    assert report.startswith("skipped 6 frames: 2 IP, not UDP: protocol 6 (TCP) (first: packet 5)")
    assert "1 WSMP payload that is no J2735 MessageFrame (first: packet 8: " in report
    assert [i.payload for i in read_pcap(path, psids=frozenset({0x87})).items] == [MAP]


def test_an_80211_ocb_capture_of_a_radio_imports_its_wsmp_frames(tmp_path: Path) -> None:
    import scapy.all as scapy

    def ocb(body: bytes, flags: str = "") -> Any:
        """A radiotap + 802.11 QoS data frame to broadcast (OCB: wildcard BSSID)."""
        return (
            scapy.RadioTap(present="Flags", Flags=flags)
            / scapy.Dot11(type=2, subtype=8, addr1="ff:ff:ff:ff:ff:ff", addr3="ff:ff:ff:ff:ff:ff")
            / scapy.Dot11QoS()
            / scapy.LLC(dsap=0xAA, ssap=0xAA, ctrl=3)
            / scapy.SNAP(OUI=0, code=0x88DC)
            / scapy.Raw(body)
        )

    packets = [
        ocb(_wsmp(b"\x80\x02", wrap_unsecured(SPAT))),
        ocb(_wsmp(b"\x80\x02", wrap_unsecured(SPAT)), flags="badFCS"),
        scapy.RadioTap() / scapy.Dot11(type=0, subtype=8) / scapy.Dot11Beacon(),
        ocb(_wsmp(b"\x20", wrap_unsecured(encode_frame(rig_bsm())))),
    ]
    for k, packet in enumerate(packets):
        packet.time = T0 + 0.1 * k
    path = tmp_path / "ocb.pcap"
    scapy.wrpcap(str(path), packets)
    capture = read_pcap(path)
    assert [i.payload for i in capture.items] == [SPAT, encode_frame(rig_bsm())]
    assert dict(capture.skipped.counts) == {
        "802.11 frame with a bad FCS": 1,
        "802.11 management or control frame": 1,
    }
    ng = tmp_path / "ocb.pcapng"
    scapy.wrpcapng(str(ng), packets)
    assert [i.payload for i in read_pcap(ng).items] == [SPAT, encode_frame(rig_bsm())]


def test_a_pcap_written_by_scapy_gives_its_udp_frames_bare_or_in_1609_2(
    tmp_path: Path, sign: Callable[[bytes], bytes]
) -> None:
    import scapy.all as scapy

    packets = []
    for k, (port, body) in enumerate(
        [(47900, SPAT), (47900, wrap_unsecured(SPAT)), (47900, sign(SPAT)), (5000, SPAT)]
    ):
        pkt = (
            scapy.Ether()
            / scapy.IP(src="127.0.0.1", dst="127.0.0.1")
            / scapy.UDP(dport=port)
            / scapy.Raw(body)
        )
        pkt.time = T0 + 0.1 * k
        packets.append(pkt)
    tcp = scapy.Ether() / scapy.IP(src="127.0.0.1", dst="127.0.0.1") / scapy.TCP() / scapy.Raw(SPAT)
    tcp.time = T0 + 0.5
    path = tmp_path / "rsu.pcap"
    scapy.wrpcap(str(path), [*packets, tcp])
    capture = read_pcap(path, udp_port=47900)
    assert [i.payload for i in capture.items] == [SPAT] * 3
    assert [i.unix_s for i in capture.items] == pytest.approx([T0, T0 + 0.1, T0 + 0.2], abs=1e-6)
    assert dict(capture.skipped.counts) == {
        "UDP to another port than --udp-port 47900": 1,
        "IP, not UDP: protocol 6 (TCP)": 1,
    }
    assert len(read_pcap(path).items) == 4  # every UDP datagram, TCP left out


def test_the_cli_says_what_a_capture_skipped_and_refuses_one_with_nothing_to_import(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "radio.pcap"
    path.write_bytes(_pcap(1, [_ether(0x88DC, _wsmp(b"\x80\x02", SPAT)), _ether(0x0806, b"")]))
    assert main(["import", "--pcap", str(path), "--out", str(tmp_path / "d.mcap")]) == 0
    out = " ".join(capsys.readouterr().out.split())  # the console folds at 80 columns
    assert "radio.pcap: 1 frames imported, skipped 1 frames: 1 not WSMP or IP: ethertype" in out
    path.write_bytes(_pcap(1, [_ether(0x88DC, _wsmp(b"\x80\x07", SPAT))] * 3))
    argv = ["import", "--pcap", str(path), "--out", str(tmp_path / "e.mcap")]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "nothing to import" in err and "3 WSMP with PSID 0x87" in err
    assert not (tmp_path / "e.mcap").exists()
    assert main([*argv, "--psid", "0x87"]) == 0
    assert "3 frames imported, skipped no frame" in capsys.readouterr().out


def test_a_file_that_is_no_capture_or_of_another_link_type_is_refused(tmp_path: Path) -> None:
    path = tmp_path / "x.pcap"
    path.write_bytes(b"not a capture at all")
    with pytest.raises(FieldLogError, match="x.pcap: not a pcap or pcapng file"):
        read_pcap(path)
    path.write_bytes(_pcap(228, [b"\x45"]))
    with pytest.raises(FieldLogError, match="link type 228 is not read"):
        read_pcap(path)
