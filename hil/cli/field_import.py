"""`rlrws-hil import`: field logs (J2735 hex, pcap captures, python-can logs, NMEA) into a
recording; for each capture, what it imported and what it skipped, by kind and count."""

from __future__ import annotations

import argparse
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING

from rich.console import Console

from hil.cli.arguments import CliError, parse_out_file, parse_utc
from hil.recordings.wsmp import p_encode
from hil.suite.matrix import RunFn
from hil.suite.progress import step_progress

if TYPE_CHECKING:
    from hil.cli.arguments import Subcommands
    from hil.recordings.field_import import Item, PcapImport


def add_parser(sub: Subcommands) -> None:
    imp = sub.add_parser(
        "import",
        help="turn field logs (J2735 hex or pcap, python-can logs, NMEA) into a recording",
        description="Write the recording a vehicle's recorder would have made from field logs "
        "(hil.recordings.field_import): replay it with `rlrws-hil replay`.",
    )
    imp.add_argument(
        "--j2735",
        type=Path,
        action="append",
        default=[],
        metavar="FILE",
        help="'UNIX_TIME HEX' lines of J2735 MessageFrames (repeatable)",
    )
    imp.add_argument(
        "--can",
        type=Path,
        action="append",
        default=[],
        metavar="FILE",
        help="a CAN log python-can reads: .asc, .blf, .log, .trc (repeatable)",
    )
    imp.add_argument(
        "--pcap",
        type=Path,
        action="append",
        default=[],
        metavar="FILE",
        help="a pcap or pcapng capture of WSMP frames (Ethernet, 802.11, radiotap) or UDP "
        "datagrams, each a MessageFrame, bare or in IEEE 1609.2 (repeatable)",
    )
    imp.add_argument("--udp-port", type=int, help="with --pcap: only datagrams to this port")
    imp.add_argument(
        "--psid",
        type=_psid,
        action="append",
        metavar="PSID",
        help="with --pcap: import WSMs under this PSID, e.g. 0x82 (repeatable; default: "
        "0x20 BSM and 0x82 SPaT/MAP)",
    )
    imp.add_argument("--can-channel", default="vehicle", help="default: %(default)s")
    imp.add_argument(
        "--nmea",
        type=Path,
        action="append",
        default=[],
        metavar="FILE",
        help="NMEA with RMC sentences: the ego's GNSS (repeatable)",
    )
    imp.add_argument("--utc-epoch", type=parse_utc, help="UTC of t = 0 (default: the first input)")
    imp.add_argument("--out", type=parse_out_file, required=True, metavar="DRIVE.mcap")
    imp.add_argument("--force", action="store_true", help="replace an existing --out")
    imp.set_defaults(handler=handle)


def _psid(text: str) -> int:
    """A PSID as given on the command line: decimal or 0x-hex, p-encodable (1-4 octets)."""
    try:
        value = int(text, 0)
        p_encode(value)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a PSID (0 to 0x1020407F): {text!r}") from None
    return value


def _capture(path: Path, capture: PcapImport, skips: list[str]) -> list[Item]:
    """A capture's items, what it skipped said in `skips`."""
    skips.append(f"{path}: {len(capture.items):,} frames imported, {capture.skipped}")
    return capture.items


def handle(args: argparse.Namespace, _run_fn: RunFn | None, console: Console) -> int:
    from hil.recordings.field_import import (
        J2735_PSIDS,
        FieldLogError,
        check_out,
        read_can_log,
        read_j2735_hex,
        read_nmea,
        read_pcap,
        write_recording,
    )

    psids = frozenset(args.psid) if args.psid else J2735_PSIDS
    skips: list[str] = []

    def pcap(path: Path) -> list[Item]:
        return _capture(path, read_pcap(path, args.udp_port, psids), skips)

    readers: list[tuple[Path, Callable[[Path], list[Item]]]] = [
        *((path, read_j2735_hex) for path in args.j2735),
        *((path, pcap) for path in args.pcap),
        *((path, lambda p: read_can_log(p, args.can_channel)) for path in args.can),
        *((path, read_nmea) for path in args.nmea),
    ]
    try:
        check_out(args.out, args.force)
        items: list[Item] = []
        with step_progress(console, "steps") as progress:
            for done, (path, read) in enumerate(readers):
                progress(done, len(readers) + 1, f"reading {path.name}")
                items += read(path)
            progress(len(readers), len(readers) + 1, f"writing {args.out.name}")
            out = write_recording(items, args.out, args.utc_epoch)
            progress(len(readers) + 1, len(readers) + 1, "")
    except (FieldLogError, ValueError) as exc:
        read = f" (read: {'; '.join(skips)})" if skips else ""
        raise CliError(f"{exc}{read}", 2) from None
    for line in skips:
        console.print(line, markup=False, highlight=False)
    console.print(f"{len(items)} inputs written to {out}")
    return 0
