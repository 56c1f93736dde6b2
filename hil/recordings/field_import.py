"""Field logs into a replayable recording: `rlrws-hil import ... --out drive.mcap`.

What a vehicle's logs hold becomes the recording a vehicle's own recorder would have made
(raw channels of `rlrws.bus.recorder.McapSink`, `log_time` = arrival, the `rlrws` metadata,
the decoded channels added after), so `rlrws-hil replay drive.mcap` feeds it to any warner:

- `--j2735 FILE`: J2735 UPER `MessageFrame`s as hex, one a line, each after its Unix
  reception time (`1780315200.125 0013...` or `1780315200.125,0013...`); SPaT, MAP and other
  vehicles' BSMs go on `obu/v2x`.
- `--pcap FILE`: a packet capture (pcap or pcapng; `hil.recordings.capture`) as a radio
  or an RSU gives it: WSMP frames (IEEE 1609.3, ethertype 0x88DC, `hil.recordings.wsmp`)
  over Ethernet or in 802.11 OCB data frames (radiotap or 802.11 link types), each WSM
  under a J2735 PSID (`--psid`, default BSM 0x20 and SPaT/MAP 0x82) one `MessageFrame`; and
  UDP datagrams (Ethernet, Linux cooked or raw IP; IPv4 or IPv6), each payload one
  `MessageFrame` (`--udp-port` keeps only datagrams to that port); each at its packet's
  time. Every other frame, and a WSM or datagram that is no frame, is skipped and counted
  by kind: the import says what it skipped (`SkipReport`).
- A `MessageFrame` may come wrapped in IEEE 1609.2 (`Ieee1609Dot2Data`, as radios send and
  deployed RSUs forward them): unsecured data and the payload of signed data are unwrapped
  as the bus unwraps them (`rlrws.dot2.secured`). The signature is not verified: the rig
  tests a warner's decisions, not its security layer.
- `--can FILE`: any log python-can reads (`.asc`, `.blf`, `.log`, `.trc`, ...), every frame
  on `can/<--can-channel>` (default `vehicle`) at its timestamp; the decoded view decodes it
  with the vehicle DBC.
- `--nmea FILE`: `$..RMC` sentences (checksums checked) become the ego's GNSS fix: a BSM on
  `obu/gnss` (position, speed, course) at the sentence's UTC time.

The run clock's t = 0 is `--utc-epoch` (default: the earliest input, to the whole second).
A line of a text log that does not parse, or whose values no message can carry (an NMEA
speed that is not a number or beyond J2735's 163.8 m/s, a latitude beyond 90 degrees), is an
error naming the file and the line; so is a time stamp outside what a recording holds (the
Unix epoch to 2262, `rlrws.bus.mcap_format.LATEST_NS`) and a CAN frame of more than CAN FD's
64 data bytes (naming the file and the frame), and so is a CAN log python-can cannot read to
its end; nothing is written then. An existing `--out` is replaced only with `--force`.
"""

from __future__ import annotations

import math
import re
from collections import Counter
from dataclasses import dataclass, field
from datetime import UTC, datetime, timedelta
from pathlib import Path

import can

from hil.recordings.capture import CaptureError, Skipped, read_capture
from hil.recordings.wsmp import WsmpError, parse_wsmp
from rlrws.bus import keys, mcap_format
from rlrws.bus.can_zenoh import encode_can_frame
from rlrws.bus.envelope import Envelope
from rlrws.bus.mcap_format import LATEST_UNIX_S, check_recordable
from rlrws.bus.recorder import McapSink
from rlrws.bus.recording_views import add_decoded_channels
from rlrws.dot2.certificates import PSID_OF_MESSAGE_ID
from rlrws.dot2.schema import Dot2Error
from rlrws.dot2.secured import unwrap
from rlrws.j2735 import encode_frame
from rlrws.j2735.errors import DecodeError, EncodeError
from rlrws.j2735.frame import split_frame
from rlrws.j2735.messages import Bsm, BsmCore
from rlrws.j2735.timefields import moy_and_dsecond

PUBLISHER = "import"
CAN_FD_MAX_DATA = 64
"""The most data bytes of a CAN frame: CAN FD's largest DLC (ISO 11898-1:2015); classic CAN
carries 8."""
KNOTS_MPS = 1852.0 / 3600.0
EGO_ID = b"\x00\x00\x00\x01"


class FieldLogError(ValueError):
    """A log line or file that cannot be imported (names the file and the line)."""


@dataclass(frozen=True, slots=True)
class Item:
    """One input: its Unix reception time, key and payload."""

    unix_s: float
    key: str
    payload: bytes


_HEX_LINE = re.compile(r"^\s*([0-9]+(?:\.[0-9]*)?)\s*[,\s]\s*([0-9A-Fa-f]+)\s*$")


def read_j2735_hex(path: Path) -> list[Item]:
    """`UNIX_S HEX` lines (blank lines and `#` comments skipped)."""
    items = []
    for n, line in enumerate(_lines(path), start=1):
        if not line.strip() or line.lstrip().startswith("#"):
            continue
        match = _HEX_LINE.match(line)
        if match is None or len(match.group(2)) % 2:
            raise FieldLogError(f"{path}:{n}: not 'UNIX_TIME HEX': {line.strip()[:60]!r}")
        unix_s = _unix_s(float(match.group(1)), f"{path}:{n}")
        frame = _frame(bytes.fromhex(match.group(2)), f"{path}:{n}")
        items.append(Item(unix_s, keys.OBU_V2X, frame))
    return items


def _unix_s(value: float, where: str) -> float:
    """`value`, a Unix time stamp, if a recording can hold it (`LATEST_UNIX_S`); else
    FieldLogError naming `where` (a time stamp of 400 digits is an infinite float)."""
    if not 0.0 <= value <= LATEST_UNIX_S:
        raise FieldLogError(
            f"{where}: time stamp {value:.6g} is not a Unix time from 0 to {LATEST_UNIX_S} "
            "(2262, the latest a recording holds)"
        )
    return value


def _frame(data: bytes, where: str) -> bytes:
    """`data` as a MessageFrame, taken out of its IEEE 1609.2 envelope as the bus takes it
    (`rlrws.dot2.secured.unwrap`: unsecuredData, or signedData's payload, unverified);
    FieldLogError naming `where` if it is neither a frame nor an envelope of one."""
    try:
        frame = unwrap(data)
        split_frame(frame)
    except (Dot2Error, DecodeError) as err:
        message = f"{where}: not a J2735 MessageFrame, bare or in IEEE 1609.2: {err}"
        raise FieldLogError(message) from None
    return frame


J2735_PSIDS = frozenset(PSID_OF_MESSAGE_ID.values())
"""The PSIDs a WSM is imported under by default: IEEE 1609.12's BSM (0x20) and SPaT/MAP
(0x82), the services of the messages a warner reads (`rlrws.dot2.certificates`)."""
_REPORTED_KINDS = 8
"""A skip report lists this many kinds (the most frequent) and sums up the rest."""


@dataclass
class SkipReport:
    """The frames of a capture that were not imported: how many of each kind, and the
    first of each (its packet number and, where there is one, why it did not decode)."""

    counts: Counter[str] = field(default_factory=Counter)
    first: dict[str, str] = field(default_factory=dict)

    def add(self, kind: str, packet: int, detail: str = "") -> None:
        self.counts[kind] += 1
        self.first.setdefault(kind, f"packet {packet}" + (f": {detail}" if detail else ""))

    @property
    def total(self) -> int:
        return sum(self.counts.values())

    def __str__(self) -> str:
        if not self.counts:
            return "skipped no frame"
        ranked = sorted(self.counts.items(), key=lambda kc: (-kc[1], kc[0]))
        parts = [
            f"{count:,} {kind} (first: {self.first[kind]})"
            for kind, count in ranked[:_REPORTED_KINDS]
        ]
        rest = ranked[_REPORTED_KINDS:]
        if rest:
            parts.append(f"{sum(c for _, c in rest):,} of {len(rest)} other kinds")
        return f"skipped {self.total:,} frames: " + "; ".join(parts)


@dataclass(frozen=True, slots=True)
class PcapImport:
    """What a capture gave: its frames as inputs, and what it skipped."""

    items: list[Item]
    skipped: SkipReport


def read_pcap(
    path: Path, udp_port: int | None = None, psids: frozenset[int] = J2735_PSIDS
) -> PcapImport:
    """The J2735 frames of a capture (`hil.recordings.capture`: pcap or pcapng; Ethernet,
    Linux cooked, raw IP, 802.11 or radiotap), each on `obu/v2x` at its packet's time: the
    data of each WSM (IEEE 1609.3 WSMP, `hil.recordings.wsmp`) under one of `psids`, and
    each UDP datagram's payload (to `udp_port` if given). Every other frame is counted in
    the report by kind, as is a WSM or datagram whose payload is no MessageFrame, bare or in
    IEEE 1609.2: a capture holds whatever was on the air or the wire."""
    try:
        captured = list(read_capture(path))
    except CaptureError as err:
        raise FieldLogError(str(err)) from None
    wanted = ", ".join(f"0x{p:X}" for p in sorted(psids))
    items, skipped = [], SkipReport()
    for n, unix_s, what in captured:
        if isinstance(what, Skipped):
            skipped.add(what.kind, n)
            continue
        data = what.data
        if what.via == "WSMP":
            try:
                wsm = parse_wsmp(what.data)
            except WsmpError as err:
                skipped.add(err.kind, n)
                continue
            if wsm.psid not in psids:
                skipped.add(f"WSMP with PSID 0x{wsm.psid:X} (not {wanted}: see --psid)", n)
                continue
            data = wsm.data
        elif udp_port is not None and what.udp_port != udp_port:
            skipped.add(f"UDP to another port than --udp-port {udp_port}", n)
            continue
        try:
            frame = _frame(data, f"{path}: packet {n}")
        except FieldLogError as err:
            detail = str(err).split("IEEE 1609.2: ", 1)[-1]
            skipped.add(f"{what.via} payload that is no J2735 MessageFrame", n, detail)
            continue
        items.append(Item(_unix_s(unix_s, f"{path}: packet {n}"), keys.OBU_V2X, frame))
    return PcapImport(items, skipped)


def read_can_log(path: Path, channel: str = "vehicle") -> list[Item]:
    """Every frame of a python-can log, on `can/<channel>`; FieldLogError naming the file
    (and the frame, counted from 1) for a file python-can cannot read to its end (a BLF
    shorter than its header states), a frame of
    more than `CAN_FD_MAX_DATA` bytes or a time stamp a recording cannot hold."""
    key = keys.can(channel)
    # python-can's ASC reader gives times from the log's start unless told: its header has
    # the absolute start, as the other formats' frames do
    absolute = {"relative_timestamp": False} if path.suffix.lower() == ".asc" else {}
    items = []
    try:
        reader = can.LogReader(str(path), **absolute)
        if isinstance(reader, can.BLFReader) and path.stat().st_size < reader.file_size:
            raise FieldLogError(  # python-can reads a cut BLF to its cut without a word
                f"{path}: cut short: its header states {reader.file_size:,} bytes, the file "
                f"has {path.stat().st_size:,}"
            )
        for n, msg in enumerate(reader, start=1):
            if msg.is_error_frame:
                continue
            if len(msg.data) > CAN_FD_MAX_DATA:
                raise FieldLogError(
                    f"{path}: frame {n}: {len(msg.data)} data bytes, more than CAN FD's "
                    f"{CAN_FD_MAX_DATA}"
                )
            unix_s = _unix_s(msg.timestamp, f"{path}: frame {n}")
            items.append(Item(unix_s, key, encode_can_frame(msg)))
    except FieldLogError:
        raise
    except Exception as err:  # noqa: BLE001 - python-can's readers raise what parsing met
        # (struct.error, zlib.error, BLFParseError, ValueError...): any is a file not read
        raise FieldLogError(
            f"{path}: not a CAN log python-can reads: {type(err).__name__}: {err}"
        ) from None
    return items


def _nmea_checksum_ok(sentence: str) -> bool:
    body, _, given = sentence[1:].partition("*")
    value = 0
    for ch in body:
        value ^= ord(ch)
    return given[:2].upper() == f"{value:02X}"


def _nmea_degrees(value: str, hemisphere: str) -> float:
    dot = value.index(".")
    degrees = float(value[: dot - 2]) + float(value[dot - 2 :]) / 60.0
    return -degrees if hemisphere in ("S", "W") else degrees


def read_nmea(path: Path) -> list[Item]:
    """`$..RMC` fixes as the ego's GNSS BSMs (other sentences skipped)."""
    items = []
    count = 0
    for n, line in enumerate(_lines(path), start=1):
        sentence = line.strip()
        if not sentence.startswith("$") or sentence[3:6] != "RMC":
            continue
        if not _nmea_checksum_ok(sentence):
            raise FieldLogError(f"{path}:{n}: NMEA checksum wrong: {sentence[:60]!r}")
        fields = sentence.split("*")[0].split(",")
        try:
            hhmmss, status, lat, ns, lon, ew, knots, course, ddmmyy = fields[1:10]
            if status != "A":
                continue  # no valid fix: nothing to send
            utc = datetime.strptime(ddmmyy + hhmmss.split(".")[0], "%d%m%y%H%M%S").replace(
                tzinfo=UTC
            )
            if "." in hhmmss:
                utc += timedelta(seconds=float("0." + hhmmss.split(".")[1]))
            core = BsmCore(
                msg_count=count % 128,
                temp_id=EGO_ID,
                dsecond_ms=moy_and_dsecond(utc)[1],
                lat_deg=_nmea_degrees(lat, ns),
                lon_deg=_nmea_degrees(lon, ew),
                speed_mps=float(knots) * KNOTS_MPS if knots else None,
                heading_deg=float(course) % 360.0 if course else None,
            )
            frame = encode_frame(Bsm(core))
        except (ValueError, IndexError, EncodeError) as err:
            raise FieldLogError(f"{path}:{n}: not an RMC fix: {err}") from None
        count += 1
        items.append(Item(utc.timestamp(), keys.OBU_GNSS, frame))
    return items


def _lines(path: Path) -> list[str]:
    try:
        return path.read_text(encoding="utf-8", errors="strict").splitlines()
    except (OSError, UnicodeDecodeError) as err:
        raise FieldLogError(f"cannot read {path}: {err}") from None


def check_out(out: Path, force: bool = False) -> None:
    """FieldLogError unless `out` may be written: not there, or a file and `force`."""
    if out.is_dir():
        raise FieldLogError(f"--out {out} is a folder: name the recording's file")
    if out.exists() and not force:
        raise FieldLogError(f"--out {out} exists: give --force to replace it")


def write_recording(items: list[Item], out: Path, utc_epoch: datetime | None = None) -> Path:
    """The recording of `items` (sorted by time) at `out`, decoded channels added."""
    if not items:
        raise FieldLogError("nothing to import: no input in the given files")
    items = sorted(items, key=lambda i: i.unix_s)
    if utc_epoch is None:
        utc_epoch = datetime.fromtimestamp(math.floor(items[0].unix_s), tz=UTC)
    try:
        check_recordable(utc_epoch)
    except ValueError as err:
        raise FieldLogError(f"--utc-epoch: {err}") from None
    epoch_unix_s = utc_epoch.timestamp()
    epoch_ns = mcap_format.epoch_ns(utc_epoch)
    out.parent.mkdir(parents=True, exist_ok=True)
    partial = out.with_name(f".{out.name}.partial")  # `out` is replaced only when complete
    sink = McapSink(
        partial,
        {
            "run_id": "import",
            "time_mode": "realtime",
            "log_time": "clock",
            "utc_epoch": utc_epoch.isoformat(),
            "utc_epoch_ns": str(epoch_ns),
            "time_unit": "ns since the Unix epoch (UTC); run clock t = time - utc_epoch",
        },
        epoch_ns,
    )
    seqs: dict[str, int] = {}
    try:
        try:
            for item in items:
                t_s = item.unix_s - epoch_unix_s
                seq = seqs[item.key] = seqs.get(item.key, -1) + 1
                sink.write(Envelope(PUBLISHER, seq, t_s, t_s, item.key), t_s, item.payload)
        finally:
            sink.finish()
        add_decoded_channels(partial)
        partial.replace(out)
    finally:
        partial.unlink(missing_ok=True)
    return out
