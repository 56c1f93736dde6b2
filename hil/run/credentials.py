"""Credentials of a run without the rig, for processes started by hand (a bench setup).

    python -m hil.run.credentials --run-id example --out DIR [--shadow baseline ...] [--display]

writes into the new private directory DIR (mode 0700, files 0600) the hub's `access.json` (the
access control of the rig's participant table, `hil.run.participants.access_policy`) and one
`<name>.json` per process (`rlrws-warner`, `recorder`, `rsu-sim`, `obu-sim`, `rig`, the shadow
warners, the python-can tools named by `--can-tool`, with `--display` the browser display's
`display.json`, read-only: `rlrws-display --endpoint ... --credentials DIR/display.json`).
Start the hub with `python -m rlrws.bus.hub --run-id example --access DIR/access.json` and
give each process `credentials_file = "DIR/<name>.json"` in its config's `[node.bus]` (a
python-can tool: the bus kwarg `credentials_file=DIR/<name>.json`).
"""

from __future__ import annotations

import sys
from pathlib import Path

from pydantic import ValidationError

from hil.run.display_process import display
from hil.run.participants import PARTICIPANTS, access_policy, shadow
from rlrws.bus.access import write_run_credentials
from rlrws.common.input_errors import OneLineParser


def main(argv: list[str] | None = None) -> int:
    parser = OneLineParser(prog="python -m hil.run.credentials", description=__doc__)
    parser.add_argument("--run-id", required=True)
    parser.add_argument("--out", type=Path, required=True, help="a new directory")
    parser.add_argument("--shadow", action="append", default=[], metavar="WARNER")
    parser.add_argument(
        "--can-tool",
        action="append",
        default=[],
        metavar="NAME",
        help="a user for a python-can tool on the vehicle CAN (bus kwarg credentials_file)",
    )
    parser.add_argument(
        "--display",
        action="store_true",
        help="a user for rlrws-display, with the display's read-only rights",
    )
    args = parser.parse_args(argv)

    table = (
        *PARTICIPANTS,
        *(shadow(name) for name in args.shadow),
        *((display(0),) if args.display else ()),
    )
    try:
        policy = access_policy(table, args.run_id, args.can_tool)
        files = write_run_credentials(policy, args.out)
    except (ValidationError, ValueError, OSError) as err:
        print(f"hil.run.credentials: {err}", file=sys.stderr)
        return 2
    for name, path in sorted(files.items()):
        print(f"{name}: {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
