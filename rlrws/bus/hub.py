"""A standalone hub: the Zenoh router every other session of a run connects to.

The rig opens the hub itself (its node's bus is `BusSettings.hub(...)`); this command is for
runs without the rig, e.g. a bench vehicle where the warner, the OBU and python-can tools meet:

    python -m rlrws.bus.hub --run-id RUN --port 7447

It is a node like any other (heartbeat on `node/hub/status`), stopped by SIGTERM/SIGINT.
"""

from __future__ import annotations

import argparse
import logging
import sys

from pydantic import ValidationError

from rlrws.bus.config import DEFAULT_PORT, BusSettings
from rlrws.bus.node import Node, NodeSettings


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--run-id", default="default")
    parser.add_argument("--port", type=int, default=DEFAULT_PORT, help="on 127.0.0.1")
    parser.add_argument("--name", default="hub")
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(name)s %(message)s")
    try:
        node = Node(NodeSettings(name=args.name, bus=BusSettings.hub(args.run_id, args.port)))
    except (ValidationError, ConnectionError) as err:
        print(f"hub: {err}", file=sys.stderr)
        return 2
    node.run()
    return 0


if __name__ == "__main__":
    sys.exit(main())
