"""`rlrws-j2735`: inspect and craft UPER MessageFrames.

    rlrws-j2735 decode --hex 0013...          canonical JSON of one frame
    rlrws-j2735 decode FILE [FILE ...]        each FILE: hex text, or the raw UPER bytes
    rlrws-j2735 encode FILE.json              UPER hex of a canonical-JSON MessageFrame

One JSON document per frame on stdout; a frame that cannot be decoded is reported on stderr
(file, message type, reason) and makes the exit status 1. Bad usage or unreadable files: 2.
"""

from __future__ import annotations

import argparse
import json
import os
import string
import sys
from collections.abc import Sequence
from pathlib import Path

from rlrws.common.input_errors import OneLineParser
from rlrws.j2735.canonical import from_canonical, to_canonical
from rlrws.j2735.errors import DecodeError, EncodeError
from rlrws.j2735.frame import decode_raw, encode_raw

_HEX_TEXT = set(string.hexdigits + string.whitespace)


def _parser() -> argparse.ArgumentParser:
    parser = OneLineParser(prog="rlrws-j2735", description=__doc__.split("\n")[0])
    sub = parser.add_subparsers(dest="command", required=True)
    dec = sub.add_parser("decode", help="print the canonical JSON of UPER MessageFrames")
    src = dec.add_mutually_exclusive_group(required=True)
    src.add_argument("--hex", help="one frame as hex")
    src.add_argument("files", nargs="*", default=[], metavar="FILE", help="hex or binary files")
    enc = sub.add_parser("encode", help="print the UPER hex of a canonical-JSON MessageFrame")
    enc.add_argument("file", metavar="FILE.json")
    return parser


def frame_bytes(content: bytes) -> bytes:
    """A file's frame: hex text if it is all hex digits and whitespace, else raw bytes."""
    try:
        text = content.decode("ascii")
    except UnicodeDecodeError:
        return content
    if text.strip() and set(text) <= _HEX_TEXT:
        compact = "".join(text.split())
        if len(compact) % 2 == 0:
            return bytes.fromhex(compact)
    return content


def _decode(label: str, data: bytes) -> bool:
    try:
        print(json.dumps(to_canonical(decode_raw(data)), indent=1, sort_keys=True))
    except DecodeError as exc:
        print(f"{label}: {exc}", file=sys.stderr)
        return False
    return True


def main(argv: Sequence[str] | None = None) -> int:
    try:
        return _run(_parser().parse_args(argv))
    except BrokenPipeError:  # `rlrws-j2735 decode ... | head`: the reader left, not an error
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0


def _bad_input(message: str) -> int:
    """Bad usage or an unreadable file: one line in the project's style, exit code 2."""
    print(f"rlrws-j2735: {message}", file=sys.stderr)
    return 2


def _run(args: argparse.Namespace) -> int:
    if args.command == "decode":
        if args.hex is not None:
            try:
                data = bytes.fromhex(args.hex)
            except ValueError:
                return _bad_input("--hex: not a hex string")
            return 0 if _decode("--hex", data) else 1
        ok = True
        for name in args.files:
            try:
                content = Path(name).read_bytes()
            except OSError as exc:
                return _bad_input(f"{name}: cannot read: {exc.strerror}")
            ok = _decode(name, frame_bytes(content)) and ok
        return 0 if ok else 1
    try:
        obj = json.loads(Path(args.file).read_text())
    except OSError as exc:
        return _bad_input(f"{args.file}: cannot read: {exc.strerror}")
    except json.JSONDecodeError as exc:
        return _bad_input(f"{args.file}: not JSON: {exc}")
    try:
        raw = from_canonical(obj)
        print(encode_raw(raw.message_id, raw.value).hex())
    except EncodeError as exc:
        print(f"{args.file}: {exc}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
