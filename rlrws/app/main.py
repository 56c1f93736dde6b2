"""`rlrws-warner --config FILE`: the red light running warner, the device under test.

Decodes SPaT/MAP/BSM from `P/obu/v2x`, the ego's GNSS BSM from `P/obu/gnss` and the vehicle
CAN from `P/can/<channel>` (or a python-can interface such as socketcan), and V2X also from
a real RSU's UDP forward (`v2x_udp.listen`, `rlrws.app.udpport`); predicts every
`predict_period_s`, warns every `warn_period_s` (and at once, between two warnings, when
the inputs turn bad: `WarnerShell.alarm`); publishes each warning as JSON on
`P/warner/warning` and as RLRWS_WARNING on the vehicle CAN, and beside it, when the core
planned it against a traffic prediction, what it believed on `P/warner/prediction`
(`rlrws.messages.prediction`).
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Sequence
from datetime import datetime
from typing import NoReturn

import can

from rlrws.app.canport import BusKeyPort, CanPort, PythonCanPort
from rlrws.app.inputs import BacklogLosses
from rlrws.app.output import cluster_frame
from rlrws.app.settings import WarnerAppSettings
from rlrws.app.shell import Cycle, WarnerShell, message_psid
from rlrws.app.udpport import UdpV2xPort
from rlrws.app.warmup import BackgroundCore, CoreLoadError
from rlrws.bus import Drops, Envelope, Node, dbc, keys
from rlrws.bus.process import process_main
from rlrws.bus.process_exit import exit_after
from rlrws.common.types import WarningStatus
from rlrws.core.registry import warner_plugin
from rlrws.dot2.pki import PkiError
from rlrws.messages.warning import WarningMessage

log = logging.getLogger("rlrws.app")


EXIT_CORE_FAILED = 1
SAME_INSTANT_S = 1e-9
"""A prediction this close before the next warning is at that warning's instant."""


class _Ports:
    """The CAN port, with the UDP V2X listener closed along with it."""

    def __init__(self, can_port: CanPort, udp: UdpV2xPort) -> None:
        self._can = can_port
        self.udp = udp

    def send(self, msg: can.Message, now_s: float) -> None:
        self._can.send(msg, now_s)

    def close(self) -> None:
        self._can.close()
        self.udp.close()


def build(
    settings: WarnerAppSettings, failures: list[CoreLoadError] | None = None
) -> tuple[Node, CanPort]:
    """The warner node, wired and not started, and its CAN port (close it after the run).

    The core loads in the background from here on (`BackgroundCore`); if it cannot be built
    the error is logged, appended to `failures` and the node stopped."""
    verifier = settings.security.verifier(message_psid)  # PkiError before anything starts
    node = Node(settings.node)
    clock = node.clock
    epoch = clock.utc_epoch

    def to_clock_s(utc: datetime) -> float:
        return (utc - epoch).total_seconds()

    def core_failed(err: CoreLoadError) -> None:
        log.error("%s: stopping", err)
        if failures is not None:
            failures.append(err)
        node.stop()

    # Not ready until the core is built: a rig gives the process a CPU core of its own until
    # then (`hil.run.cpus`), a monitor sees a warner still starting up.
    node.set_ready(False)
    graded = warner_plugin(settings.warner.algorithm).graded
    core = BackgroundCore(
        settings.warner, on_failure=core_failed, on_ready=lambda: node.set_ready(True)
    )
    core.prepare()  # while the node connects and the first inputs come in
    shell = WarnerShell(
        core,
        settings.warner.algorithm,
        settings.staleness,
        utc_at=clock.utc_at,
        to_clock_s=to_clock_s,
        matcher=settings.matcher,
        inputs=settings.inputs,
        plausibility=settings.plausibility,
        verifier=verifier,
        spat_timing=settings.spat_timing,
        monitor=settings.monitor,
    )
    warning_pub = node.publisher(settings.warning_key, settings.output)
    prediction_key = settings.prediction_key
    prediction_pub = (
        node.publisher(prediction_key, settings.output) if prediction_key is not None else None
    )
    port: CanPort
    if settings.can.interface is None:
        link = settings.output if settings.cluster_frame else None
        port = BusKeyPort(
            node, settings.can, link, shell.on_can, shell.on_can_error, settings.inputs.can()
        )
    else:
        try:
            port = PythonCanPort(node, settings.can, shell.on_can)
        except (can.CanError, OSError):
            node.close()
            raise

    losses = BacklogLosses(settings.inputs.max_replaced_per_cycle)
    udp: UdpV2xPort | None = None

    def dropped() -> dict[str, Drops]:
        """What the node's backlogs and the UDP port's kernel buffer dropped so far."""
        return node.dropped() | (udp.dropped() if udp is not None else {})

    def publish(cycle: Cycle, now_s: float, beat: bool = True) -> None:
        """The warning on the bus and the cluster CAN; `beat`: the heartbeat too (a cycle's
        warning; an alarm between two leaves it to the next, so heartbeats keep the cycle)."""
        out = cycle.output
        warning_pub.put(
            WarningMessage.from_output(
                out,
                cycle.reason,
                shell.freshness.ages(now_s),
                dict(shell.counters),
                cycle.diagnostics,
                graded,
            ).to_json_bytes(),
            created_s=now_s,
        )
        if settings.cluster_frame:
            try:
                port.send(dbc.encode(cluster_frame(out), timestamp_s=now_s), now_s)
            except (dbc.DbcError, can.CanError) as exc:
                shell.counters["cluster.send_errors"] += 1
                log.warning("cluster frame not sent: %s", exc)
        if prediction_pub is not None and cycle.believed is not None:
            try:  # what the core believed, beside its warning: never at the warning's cost
                prediction_pub.put(cycle.believed.message().to_json_bytes(), created_s=now_s)
            except ValueError as exc:  # not finite, or over the bus's payload limit
                shell.counters["prediction.send_errors"] += 1
                log.warning("prediction not sent: %s", exc)
        if beat:
            state = "degraded" if out.status is WarningStatus.DEGRADED else "ok"
            node.status(state, cycle.reason if state == "degraded" else None, **shell.counters)

    def decided_at(due_s: float) -> float:
        """A timer's decision is made now: one that fires late in realtime (after inputs
        handled since it fell due) must not make those inputs younger than the decision (a
        negative age); in lockstep the clock is the due time."""
        return max(due_s, clock.now_s())

    def on_predict(due_s: float) -> None:
        now_s = decided_at(due_s)
        shell.predict(now_s)
        if warn_timer.due_s - due_s <= SAME_INSTANT_S or not shell.advising:
            return  # the warning of this instant comes next and says it; or nothing is shown
        alarm = shell.alarm(now_s, losses.peek(dropped()))
        if alarm is not None:
            publish(alarm, now_s, beat=False)
            predict_timer.sends = shell.advising  # the alarm took the value back

    def on_warn(due_s: float) -> None:
        now_s = decided_at(due_s)
        publish(shell.warn(now_s, losses.lost(dropped())), now_s)
        predict_timer.sends = shell.advising

    # Inputs only update the shell; the warning timer is the output, and the prediction
    # timer's too when the inputs turn bad between two warnings (`WarnerShell.alarm`), which
    # it can only while a warning shows a value (`shell.advising`, which only a warning or an
    # alarm changes): the prediction timer says it sends while one does. Declared so, the
    # warner is quiet between its timers, or until its next warning while nothing is shown,
    # and lockstep runs it alongside SUMO.
    def on_v2x(payload: bytes, meta: Envelope) -> None:
        shell.on_v2x(payload, arrived_s(meta))

    def on_gnss(payload: bytes, meta: Envelope) -> None:
        shell.on_gnss(payload, arrived_s(meta))

    def arrived_s(meta: Envelope) -> float:
        return meta.arrived_s if meta.arrived_s is not None else clock.now_s()

    node.subscribe(keys.OBU_V2X, on_v2x, sends=False, backlog=settings.inputs.v2x())
    if settings.v2x_udp.listen is not None:
        try:
            udp = UdpV2xPort(node, settings.v2x_udp, shell.on_v2x, shell.counters)
        except OSError:
            port.close()
            node.close()
            raise
        port = _Ports(port, udp)
    node.subscribe(keys.OBU_GNSS, on_gnss, sends=False, backlog=settings.inputs.gnss())
    predict_timer = node.timer(settings.predict_period_s, on_predict, sends=shell.advising)
    warn_timer = node.timer(settings.warn_period_s, on_warn)
    return node, port


def main(argv: Sequence[str] | None = None) -> int:
    failures: list[CoreLoadError] = []

    def start(settings: WarnerAppSettings) -> tuple[Node, Callable[[], int | None]]:
        node, port = build(settings, failures)

        def close() -> int | None:
            port.close()
            return EXIT_CORE_FAILED if failures else None

        return node, close

    return process_main(
        argv,
        WarnerAppSettings,
        "rlrws-warner",
        __doc__.splitlines()[0],
        start,
        (ConnectionError, can.CanError, OSError, PkiError),
        lambda s: (
            f"algorithm {s.warner.algorithm}, {s.node.time_mode} clock, run {s.node.bus.run_id}"
        ),
    )


def cli() -> NoReturn:
    """The `rlrws-warner` console script: `main`, then a quick exit (see `process_exit`)."""
    exit_after(main)


if __name__ == "__main__":
    cli()
