"""A small demo node: the smallest real process built on the runtime (used by the tests).

It ticks on `demo/<name>/tick`, counts the ticks of the other demo nodes (reported in its
heartbeat as `heard_<name>`), and answers each `demo/ping` on `demo/<name>/pong` through an
emulated link. `python -m rlrws.bus.demo --config FILE.json` runs it until SIGTERM/SIGINT.
"""

from __future__ import annotations

import sys
from collections.abc import Callable

from pydantic import ConfigDict, Field

from rlrws.bus.envelope import Envelope
from rlrws.bus.link import LinkSettings
from rlrws.bus.node import Node, NodeSettings
from rlrws.bus.process import nothing_to_close, process_main
from rlrws.common.settings_file import StrictNumbers


class DemoSettings(StrictNumbers):
    """The demo node's settings file."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    node: NodeSettings
    tick_period_s: float = Field(0.1, gt=0)
    pong_link: LinkSettings = Field(default_factory=LinkSettings)


def build(settings: DemoSettings) -> Node:
    """A node wired as described in the module docstring (not started)."""
    node = Node(settings.node)
    tick = node.publisher(f"demo/{node.name}/tick")
    pong = node.publisher(f"demo/{node.name}/pong", settings.pong_link)
    heard: dict[str, int] = {}

    def on_tick(_payload: bytes, meta: Envelope) -> None:
        if meta.publisher != node.name:
            heard[meta.publisher] = heard.get(meta.publisher, 0) + 1
            node.status("ok", **{f"heard_{meta.publisher}": heard[meta.publisher]})

    node.subscribe("demo/*/tick", on_tick)
    node.subscribe("demo/ping", lambda payload, _meta: pong.put(payload))
    node.timer(settings.tick_period_s, lambda now_s: tick.put(f"{now_s:.3f}".encode()))
    return node


def _build(settings: DemoSettings) -> tuple[Node, Callable[[], None]]:
    return build(settings), nothing_to_close


def main(argv: list[str] | None = None) -> int:
    """Run a demo node as every bus process runs (`rlrws.bus.process.process_main`)."""
    return process_main(
        argv, DemoSettings, "demo", __doc__.splitlines()[0], _build, (ConnectionError,)
    )


if __name__ == "__main__":
    sys.exit(main())
