"""The hub: the Zenoh router every other session of a run connects to.

The rig starts it as a process of the run; it also serves runs without the rig, e.g. a bench
vehicle where the warner, the OBU and python-can tools meet:

    python -m hil.run.credentials --run-id RUN --out DIR     # the run's credentials, from the table
    python -m rlrws.bus.hub --run-id RUN --port 7447 --access DIR/access.json
    python -m rlrws.bus.hub --run-id RUN --port 7447 --no-auth   # bench only: anyone may join

With an access file the hub authenticates every client (Zenoh's user-password extension) and
enforces the access control of the file's policy (`rlrws.bus.access`). It is a node like any
other (heartbeat on `node/hub/status`), stopped by SIGTERM/SIGINT; started by a rig, it gets
SIGTERM when the rig dies, also by SIGKILL (`rlrws.bus.process_exit.die_with_parent`), so no
hub outlives its run on its port.

Zenoh says what it refused only in its log: the hub prints the refused handshakes (a wrong,
unknown or missing user/password) on stdout, and with `--log-denials` also every access-control
decision, which costs a log line per message forwarded. `refusals` counts both in that log.
"""

from __future__ import annotations

import logging
import re
import sys
from collections.abc import Iterable
from pathlib import Path

import zenoh
from pydantic import ValidationError

from rlrws.bus.config import DEFAULT_PORT, BusSettings
from rlrws.bus.node import Node, NodeSettings
from rlrws.bus.process_exit import exit_after
from rlrws.common.input_errors import OneLineParser

AUTH_LOG = "zenoh_transport::unicast::establishment::accept=debug"
"""Zenoh's log of the handshakes it accepts and refuses (one line each, at debug)."""
ACL_LOG = "zenoh::net::routing::interceptor::access_control=trace"
"""Zenoh's log of every access-control decision (trace: a line per message)."""
_ANSI_RE = re.compile(r"\x1b\[[0-9;]*m")
_THREAD_RE = re.compile(r"ThreadId\((\d+)\)")
_AUTH_FAILED = "UsrPwd extension - Recv"
_CACHING_RE = re.compile(r"caching permissions for `([^`]*)`")
_DECISION_RE = re.compile(r" is (?:un)?authorized to .* on (\S+)$")


def refusals(lines: Iterable[str]) -> dict[str, int]:
    """Count what the hub's log says it refused: `auth_failed`, the handshakes refused for a
    missing, unknown or wrong user/password; `acl_denied`, the messages and declarations the
    access control denied (only logged with `--log-denials`).

    Zenoh logs, whenever it caches the permissions of a key, a decision line per message kind
    that was not asked for; those follow the line "caching permissions for `KEY`" on the same
    thread and are not counted."""
    counts = {"auth_failed": 0, "acl_denied": 0}
    caching: dict[str, str] = {}  # thread -> key whose cache lines follow
    for raw in lines:
        line = _ANSI_RE.sub("", raw).rstrip()
        if _AUTH_FAILED in line:
            counts["auth_failed"] += 1
            continue
        thread_match = _THREAD_RE.search(line)
        thread = thread_match.group(1) if thread_match else ""
        cache = _CACHING_RE.search(line)
        if cache is not None:
            caching[thread] = cache.group(1)
            continue
        decision = _DECISION_RE.search(line)
        if decision is None:
            caching.pop(thread, None)
            continue
        cached_line = "Using cached result" not in line and caching.get(thread) == decision[1]
        if cached_line:
            continue
        caching.pop(thread, None)
        if " is unauthorized to " in line:
            counts["acl_denied"] += 1
    return counts


def main(argv: list[str] | None = None) -> int:
    parser = OneLineParser(description=__doc__.splitlines()[0])
    parser.add_argument("--run-id", default="default")
    parser.add_argument("--port", type=int, default=DEFAULT_PORT, help="on 127.0.0.1")
    parser.add_argument("--name", default="hub")
    access = parser.add_mutually_exclusive_group(required=True)
    access.add_argument(
        "--access", type=Path, metavar="FILE", help="the run's access file (mode 0600)"
    )
    access.add_argument(
        "--no-auth", action="store_true", help="no authentication, no access control (bench)"
    )
    parser.add_argument(
        "--log-denials", action="store_true", help="log every access-control decision"
    )
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(name)s %(message)s")
    zenoh.init_log_from_env_or(
        ",".join(["warn", AUTH_LOG, *([ACL_LOG] if args.log_denials else [])])
    )
    try:
        bus = BusSettings.hub(args.run_id, args.port).model_copy(
            update={"access_file": args.access}
        )
        node = Node(NodeSettings(name=args.name, bus=bus))
    except (ValidationError, ConnectionError) as err:
        print(f"hub: {err}", file=sys.stderr)
        return 2
    if args.no_auth:
        logging.getLogger("hub").warning("no authentication: any local process may join")
    node.run()
    return 0


if __name__ == "__main__":
    exit_after(main)  # started by a rig: dies with it, as every process of a run
