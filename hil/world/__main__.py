"""`python -m hil.world build --out DIR` builds (or finds cached) the network and prints its path;
`python -m hil.world geometry --out DIR` prints the ingress/egress lane geometry as JSON."""

from __future__ import annotations

import json
import sys
from pathlib import Path

from hil.world.geometry import load_geometry
from hil.world.network import NetworkBuildError, build_network, default_build_dir
from rlrws.common.input_errors import OneLineParser


def main(argv: list[str] | None = None) -> int:
    parser = OneLineParser(prog="python -m hil.world", description=__doc__)
    parser.add_argument("command", choices=["build", "geometry"])
    parser.add_argument(
        "--out", type=Path, default=None, help=f"build cache folder (default {default_build_dir()})"
    )
    args = parser.parse_args(argv)
    try:
        net_file = build_network(args.out)
    except NetworkBuildError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    if args.command == "build":
        print(net_file)
    else:
        print(json.dumps(load_geometry(net_file).to_json_dict(), indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
