"""`rlrws-warner --config FILE`: the red light running warner, the device under test.

Decodes SPaT/MAP/BSM from `P/obu/v2x`, the ego's GNSS BSM from `P/obu/gnss` and the vehicle
CAN from `P/can/<channel>`; predicts every `predict_period_s`, warns every `warn_period_s`;
publishes each warning as JSON on `P/warner/warning` and as RLRWS_WARNING on the CAN channel.
"""

from __future__ import annotations

import logging
import sys
from collections.abc import Sequence
from datetime import datetime

from rlrws.app.config import EXIT_CONFIG, settings_from_argv
from rlrws.app.output import cluster_frame, warning_json
from rlrws.app.settings import WarnerAppSettings
from rlrws.app.shell import WarnerShell
from rlrws.bus import Envelope, Node, dbc, keys
from rlrws.bus.can_zenoh import CanFrameError, can_message_from_payload, encode_can_frame
from rlrws.core.types import WarningStatus
from rlrws.core.warner import Warner

log = logging.getLogger("rlrws.app")


def build(settings: WarnerAppSettings) -> Node:
    """The warner node, wired and not started."""
    node = Node(settings.node)
    clock = node.clock
    epoch = clock.utc_epoch

    def to_clock_s(utc: datetime) -> float:
        return (utc - epoch).total_seconds()

    shell = WarnerShell(
        Warner(settings.warner),
        settings.warner.algorithm,
        settings.staleness,
        utc_at=clock.utc_at,
        to_clock_s=to_clock_s,
        matcher=settings.matcher,
    )
    can_key = keys.can(settings.can_channel)
    warning_pub = node.publisher(keys.WARNER_WARNING, settings.output)
    cluster_pub = node.publisher(can_key, settings.output)

    def on_can(payload: bytes, meta: Envelope) -> None:
        try:
            msg = can_message_from_payload(payload, meta)
        except CanFrameError as exc:
            shell.on_can_error(str(exc))
            return
        shell.on_can(msg, clock.now_s())

    def on_warn(now_s: float) -> None:
        cycle = shell.warn(now_s)
        out = cycle.output
        warning_pub.put(
            warning_json(
                out,
                cycle.reason,
                shell.freshness.ages(now_s),
                dict(shell.counters),
                cycle.diagnostics,
            ),
            created_s=now_s,
        )
        try:
            cluster = encode_can_frame(dbc.encode(cluster_frame(out), timestamp_s=now_s))
        except dbc.DbcError as exc:
            shell.counters["cluster.encode_errors"] += 1
            log.warning("cluster frame does not encode: %s", exc)
        else:
            cluster_pub.put(cluster, created_s=now_s)
        state = "degraded" if out.status is WarningStatus.DEGRADED else "ok"
        node.status(state, **shell.counters)

    node.subscribe(keys.OBU_V2X, lambda payload, _m: shell.on_v2x(payload, clock.now_s()))
    node.subscribe(keys.OBU_GNSS, lambda payload, _m: shell.on_gnss(payload, clock.now_s()))
    node.subscribe(can_key, on_can)
    node.timer(settings.predict_period_s, shell.predict)
    node.timer(settings.warn_period_s, on_warn)
    return node


def main(argv: Sequence[str] | None = None) -> int:
    settings = settings_from_argv(argv, WarnerAppSettings, "rlrws-warner", __doc__.splitlines()[0])
    logging.basicConfig(
        level=logging.INFO, format="%(asctime)s rlrws-warner %(levelname)s %(message)s"
    )
    try:
        node = build(settings)
    except ConnectionError as exc:
        print(f"rlrws-warner: {exc}", file=sys.stderr)
        return EXIT_CONFIG
    log.info(
        "algorithm %s, %s clock, run %s",
        settings.warner.algorithm,
        settings.node.time_mode,
        settings.node.bus.run_id,
    )
    node.run()
    return 0


if __name__ == "__main__":
    sys.exit(main())
