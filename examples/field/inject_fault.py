"""Inject an RSU fault of the rig's library into a field capture, for `rlrws-hil import` and
`rlrws-hil replay` to show what the warner makes of it.

    python examples/field/inject_fault.py CAPTURE KIND --utc-epoch T --start S \\
        [--duration D] [--target N] [--params "{ by_s = 3.0 }"] --out NEW.pcap

The capture is read as `rlrws-hil import --pcap` reads it (WSMP or UDP, each frame bare or
in IEEE 1609.2). Each SPaT and MAP is decoded with the project's codec and handed to the
fault KIND (a kind rsu-sim applies: docs/faults.md, "Kinds") as rsu-sim hands it: built
from the registry with its window, target and parameters, called on every SPaT and MAP in
order at the frame's time on the drive's clock (t = 0 at `--utc-epoch`; give `rlrws-hil
import` the same). A capture holds arrival times, not the RSU's send times, so
the window is on the receiver's clock. A message the fault changed is encoded again, one it
withholds is left out, every other frame is kept as captured.

NEW.pcap is WSMP over Ethernet (`hil.recordings.radio_capture`), every frame in an IEEE
1609.2 unsecuredData: a signature of the capture is not kept (the content it signed may
have changed; the import does not check it). BSM, SPaT and MAP frames are written, frames
of other messages left out and counted.
"""

from __future__ import annotations

import argparse
import sys
import tomllib
from collections import Counter
from collections.abc import Sequence
from datetime import datetime, timedelta
from pathlib import Path
from typing import Any

from pydantic import ValidationError

from hil.cli.arguments import parse_utc
from hil.recordings.field_import import FieldLogError, Item, read_pcap
from hil.recordings.radio_capture import write_wsmp_capture
from rlrws.dot2.certificates import PSID_OF_MESSAGE_ID
from rlrws.j2735 import DecodeError, EncodeError, MapData, Spat, decode_frame, encode_frame
from rlrws.j2735.frame import peek_message_id
from rlrws.messages.faults import KINDS, RSU, FaultError, FaultSpec
from rsu_sim.faults import RsuContext, RsuFault


class InjectError(ValueError):
    """A capture or a fault that cannot be injected (the message names which and why)."""


def _intersection_id(messages: Sequence[Spat | MapData]) -> int:
    """The first SPaT's or MAP's intersection: the RSU a fault's context describes."""
    for message in messages:
        if message.intersections:
            return message.intersections[0].id
    raise InjectError("the capture holds no SPaT or MAP of an intersection")


def _faulted(fault: RsuFault, message: Spat | MapData, now_s: float) -> Spat | MapData | None:
    if isinstance(message, Spat):
        return fault.spat(message, now_s)
    return fault.map(message, now_s)


def inject(capture: Path, spec: FaultSpec, utc_epoch: datetime, out: Path) -> Counter[str]:
    """`capture` with the fault `spec` applied to its SPaTs and MAPs, written to `out`; the
    frames by what happened to them (`kept`, `changed`, `withheld`, `not encodable`, `other
    message`). InjectError, and nothing written, for a capture or fault that does not do."""
    try:
        items = read_pcap(capture).items
    except FieldLogError as err:
        raise InjectError(str(err)) from None
    if not items:
        raise InjectError(f"{capture}: no J2735 frame to inject into")
    decoded: dict[int, Spat | MapData] = {}
    for n, item in enumerate(items):
        try:
            message = decode_frame(item.payload)
        except DecodeError:
            continue  # kept as captured: the import reports it, the warner rejects it
        if isinstance(message, Spat | MapData):
            decoded[n] = message
    epoch_s = utc_epoch.timestamp()
    context = RsuContext(
        lambda t_s: utc_epoch + timedelta(seconds=t_s), _intersection_id(list(decoded.values()))
    )
    try:
        fault: RsuFault = KINDS.build(spec, context, at=(RSU,))
    except (FaultError, ValueError) as err:
        raise InjectError(str(err)) from None
    counts: Counter[str] = Counter()
    frames: list[tuple[float, bytes]] = []
    for n, item in enumerate(items):
        payload = _payload(fault, item, decoded.get(n), item.unix_s - epoch_s, counts)
        if payload is not None:
            frames.append((item.unix_s, payload))
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        write_wsmp_capture(out, frames)
    except OSError as err:
        raise InjectError(f"cannot write {out}: {err.strerror}") from None
    return counts


def _payload(
    fault: RsuFault,
    item: Item,
    message: Spat | MapData | None,
    now_s: float,
    counts: Counter[str],
) -> bytes | None:
    """The frame to write for `item` (None: none), counted by what happened to it."""
    if peek_message_id(item.payload) not in PSID_OF_MESSAGE_ID:
        counts["other message"] += 1
        return None
    if message is None:
        counts["kept"] += 1
        return item.payload
    faulted = _faulted(fault, message, now_s)
    if faulted is None:
        counts["withheld"] += 1
        return None
    if faulted == message:
        counts["kept"] += 1
        return item.payload
    try:
        payload = encode_frame(faulted)
    except EncodeError:
        counts["not encodable"] += 1  # as rsu-sim: a message that does not encode is not sent
        return None
    counts["changed"] += 1
    return payload


def _params(text: str) -> dict[str, Any]:
    """A TOML inline table, as a scenario's `[[faults]]` gives `params`."""
    try:
        value = tomllib.loads(f"params = {text}")["params"]
    except tomllib.TOMLDecodeError as err:
        raise argparse.ArgumentTypeError(f"not a TOML inline table: {text!r} ({err})") from None
    if not isinstance(value, dict):
        raise argparse.ArgumentTypeError(f"not a TOML inline table: {text!r}")
    return value


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("capture", type=Path, metavar="CAPTURE")
    parser.add_argument("kind", metavar="KIND", help="an RSU fault kind, e.g. spat-end-unknown")
    parser.add_argument(
        "--utc-epoch", type=parse_utc, required=True, help="UTC of t = 0 on the drive's clock"
    )
    parser.add_argument("--start", type=float, required=True, help="window start (s)")
    parser.add_argument("--duration", type=float, help="window length (s); default: to the end")
    parser.add_argument("--target", type=int, help="the signal group, for kinds that take one")
    parser.add_argument(
        "--params", type=_params, default={}, help='the kind\'s parameters: "{ by_s = 3.0 }"'
    )
    parser.add_argument("--out", type=Path, required=True, metavar="NEW.pcap")
    args = parser.parse_args(argv)
    try:
        spec = FaultSpec(
            kind=args.kind,
            start_s=args.start,
            duration_s=args.duration,
            target=args.target,
            params=args.params,
        )
        counts = inject(args.capture, spec, args.utc_epoch, args.out)
    except ValidationError as err:
        wrong = "; ".join(f"{'.'.join(map(str, e['loc']))}: {e['msg']}" for e in err.errors())
        print(f"inject_fault: {wrong}", file=sys.stderr)
        return 2
    except InjectError as err:
        print(f"inject_fault: {err}", file=sys.stderr)
        return 2
    summary = ", ".join(f"{count} {what}" for what, count in sorted(counts.items()))
    print(f"{args.out}: {sum(counts.values())} frames ({summary})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
