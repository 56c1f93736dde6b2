"""The rig's bus session of one run: the hub and the run's processes started, the rig's own
node on the hub (the truth out, the warnings in, in lockstep the coordinator that grants the
time) and their orderly end.

`start_session` starts the hub, then the processes of the launch plan in its order, each
placed on its CPUs (`hil.run.cpus`), then connects the rig's node as the user `rig`.
The `BusSession` it returns is the closed loop's warning source (`hil.run.loop`): every step
it publishes the truth and brings the system to the step's time (lockstep: a grant; realtime:
the wall clock), and it shows the driver the latest warning delivered to the rig (a
`hil.sim.warning.ReceivedWarning`, built once per sample by the `WarningInbox`). It also keeps
the warner's predictions (`PredictionInbox`) and SUMO's truth of every step (`TruthTrack`), by
which they are scored.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

from hil.faults.rig import RigFault
from hil.judge.prediction_quality import TruthTrack
from hil.run.cpus import DutCore, machine_split
from hil.run.dut_command import DutSilence
from hil.run.fault_control import ProcessFaults
from hil.run.hub import RunCredentials, hub_process, hub_refusals
from hil.run.launch import LaunchPlan
from hil.run.participants import RIG, Participant, RunContext, rig_reads
from hil.run.processes import Launcher, ManagedProcess, ProcessGroup
from hil.scenarios.signal import plan_truth
from hil.sim.sumo import Truth
from hil.sim.warning import ReceivedWarning
from hil.world.reference import EGO_LEG
from rlrws.bus import keys
from rlrws.bus.access import HUB
from rlrws.bus.coordinator import LockstepCoordinator
from rlrws.bus.envelope import Envelope
from rlrws.bus.lockstep import LockstepError
from rlrws.bus.node import Node, NodeSettings
from rlrws.messages.base import MessageError
from rlrws.messages.prediction import PredictionMessage
from rlrws.messages.warning import WarningMessage

ACK_TIMEOUT_S = 30.0
"""How long the rig waits for a participant that is alive but acks nothing (a command DUT:
its silence limit instead)."""
GRANT_STEP_S = 0.3
"""While the rig does not wait for a participant, it grants it at least this much simulated
time at once (`LockstepCoordinator.min_grant_s`): a third of the rounds, whose messages and
wake-ups would be a tenth of a run's CPU; results are the same (byte-identical suite)."""


class WarningInbox:
    """The warnings delivered to the rig, each read once into a `ReceivedWarning`: the latest
    for the driver, all for the metrics."""

    def __init__(self) -> None:
        self.latest: ReceivedWarning | None = None
        self.records: list[ReceivedWarning] = []
        self.malformed = 0
        self._lock = threading.Lock()

    def on_warning(self, payload: bytes, meta: Envelope) -> None:
        try:
            message = WarningMessage.from_json(payload)
        except MessageError:
            self.malformed += 1
            return
        warning = ReceivedWarning.from_message(message, meta)
        with self._lock:
            self.latest = warning
            self.records.append(warning)

    def shown(self) -> ReceivedWarning | None:
        with self._lock:
            return self.latest


class PredictionInbox:
    """The warner's predictions delivered to the rig (`P/warner/prediction`, beside its
    warnings), each parsed once; a sample that does not parse is counted, never used."""

    def __init__(self) -> None:
        self.records: list[PredictionMessage] = []
        self.malformed = 0
        self._lock = threading.Lock()

    def on_prediction(self, payload: bytes, _meta: Envelope) -> None:
        try:
            message = PredictionMessage.from_json(payload)
        except MessageError:
            self.malformed += 1
            return
        with self._lock:
            self.records.append(message)


@dataclass
class BusSession:
    """The rig's side of the bus for one run (hub node, publishers, the children) and the
    closed loop's warning source: truth out, time on, the latest delivered warning in."""

    node: Node
    coordinator: LockstepCoordinator | None
    processes: ProcessGroup
    inbox: WarningInbox
    publish_truth: Callable[[Truth], None]
    epoch_unix_s: float
    dut_core: DutCore
    plan: LaunchPlan
    hub: ManagedProcess
    credentials: RunCredentials
    shadows: dict[str, WarningInbox] = field(default_factory=dict)
    """Each shadow warner's warnings, by warner name (recorded, never shown)."""
    realtime_thread: threading.Thread | None = None
    pacing_ms: list[float] = field(default_factory=list)
    faults: ProcessFaults | None = None
    """The rig's own faults (`hil.faults.rig`) on the processes; None without any."""
    subject_timeout_s: tuple[str, float] | None = None
    """Lockstep, a command DUT: (its name, how long it may take to be alive once the rig's
    own processes are)."""
    silence: DutSilence | None = None
    """Realtime, a command DUT: fails the run once it has sent no warning for too long."""
    refused: dict[str, int] = field(default_factory=dict)
    predictions: PredictionInbox = field(default_factory=PredictionInbox)
    """The warner's predictions (none from a warner that does not publish them)."""
    truths: TruthTrack = field(default_factory=TruthTrack)
    """SUMO's truth of every step, as the predictions are scored against it."""

    def step(self, k: int, truth: Truth) -> None:
        """Publish the step's truth and bring the system to its time (lockstep: a grant;
        realtime: first the wall clock, then the truth)."""
        self.truths.add(truth)
        if self.coordinator is None:
            self.pacing_ms.append(_pace(self.epoch_unix_s + truth.t_s))
            if self.faults is not None:
                self.faults.at(truth.t_s)
            self.publish_truth(truth)
            if self.silence is not None:
                self.silence.check(len(self.inbox.records))
        else:
            self.publish_truth(truth)
            self.coordinator.advance_to(truth.t_s, sync=False)
        if k % 10 == 0:
            self.processes.check()
            self.hub.check()

    def shown(self) -> ReceivedWarning | None:
        return self.inbox.shown()

    def clock_s(self, t_s: float) -> float:
        """Lockstep: the step's time, which the rig owns; realtime: the wall clock now."""
        return t_s if self.coordinator is not None else self.node.clock.now_s()

    def finish(self) -> None:
        """Lockstep: the participants finish the last step too (counters, recording)."""
        if self.coordinator is not None:
            self.coordinator.advance_to(self.node.clock.now_s(), sync=True)

    def wait_ready(self) -> None:
        """Until the children are up (lockstep) or t = 0 is near on the wall clock."""
        if self.coordinator is not None:
            _wait_ready(
                self.coordinator,
                self.processes,
                self.plan.observers,
                subject_timeout_s=self.subject_timeout_s,
            )
            return
        self.realtime_thread = threading.Thread(target=self.node.run, name="rig-node", daemon=True)
        self.realtime_thread.start()
        _wait_alive_realtime(self.node, self.processes, self.epoch_unix_s)

    def arrivals_s(self) -> list[float]:
        """When each of the warner's warnings reached the rig, in time order."""
        return sorted(w.arrived_s for w in self.inbox.records)

    def close(self) -> dict[str, int | None]:
        """Stop the children (the observers last: a recorder drains what is in flight), the
        rig's node and the hub; count what the hub refused; remove the run's credentials."""
        if self.faults is not None:  # a stopped warner goes on, a load stops
            self.faults.end(self.node.clock.now_s())
        self.dut_core.release()
        try:
            codes = self.processes.stop(last=self.plan.observers)
            if self.coordinator is not None:
                self.coordinator.close()
            self.node.stop()
            if self.realtime_thread is not None:
                self.realtime_thread.join(3.0)
            self.node.close()
            codes[HUB] = self.hub.stop()
            self.refused = hub_refusals(self.hub)
        finally:
            self.dut_core.close()
            self.credentials.remove()
        return codes


@dataclass
class _RigNode:
    """The rig's node with what it hears and publishes (`_rig_node`)."""

    node: Node
    inbox: WarningInbox
    shadows: dict[str, WarningInbox]
    predictions: PredictionInbox
    publish_truth: Callable[[Truth], None]
    coordinator: LockstepCoordinator | None


def start_session(
    ctx: RunContext,
    table: tuple[Participant, ...],
    plan: LaunchPlan,
    credentials: RunCredentials,
    rig_faults: Sequence[RigFault],
    *,
    shadows: Sequence[str],
    dut_core: bool,
    launcher: Launcher | None,
    command_timeout_s: float | None,
) -> BusSession:
    """Start the run's hub and processes and connect the rig's node. `command_timeout_s`: a
    command DUT's silence limit (None: the warner is this project's). On a failure every
    process started is stopped and the credentials are removed; the error propagates."""
    hub = hub_process(ctx.run_id, ctx.port, credentials, ctx.out_dir / "logs", launcher)
    lockstep = ctx.mode == "lockstep"
    placement = DutCore(
        plan.subject, machine_split() if dut_core else None, batch=lockstep, gather=lockstep
    )
    processes = ProcessGroup()
    try:
        placement.isolate()
        hub.start()  # the children and the rig's node retry connecting while it starts
        placement.place(HUB, hub.pid)
        _start_processes(plan, processes, placement, ctx, launcher)
        ack_timeout_s = ACK_TIMEOUT_S if command_timeout_s is None else command_timeout_s
        try:
            rig = _rig_node(
                ctx,
                rig_reads(table),
                plan,
                placement,
                shadows,
                processes,
                rig_faults,
                ack_timeout_s,
            )
        except ConnectionError:
            hub.check()  # a hub that died says why
            raise
    except BaseException:
        placement.close()
        processes.stop()
        hub.stop()
        credentials.remove()
        raise
    faults = None
    if rig_faults:
        logs = ctx.out_dir / "logs"
        command = plan.commands[plan.subject]
        faults = ProcessFaults(rig_faults, processes, plan.subject, command, logs, placement)
    session = BusSession(
        rig.node,
        rig.coordinator,
        processes,
        rig.inbox,
        rig.publish_truth,
        ctx.epoch_unix_s,
        placement,
        plan,
        hub,
        credentials,
        rig.shadows,
        faults=faults,
        predictions=rig.predictions,
    )
    if command_timeout_s is not None:
        session.subject_timeout_s = (plan.subject, command_timeout_s)
        if ctx.mode == "realtime":
            session.silence = DutSilence(plan.subject, command_timeout_s)
    return session


def _start_processes(
    plan: LaunchPlan,
    processes: ProcessGroup,
    placement: DutCore,
    ctx: RunContext,
    launcher: Launcher | None,
) -> None:
    """The plan's processes in its launch order, each placed on its CPUs once started."""
    for name in plan.launch:
        proc = ManagedProcess(
            name,
            plan.commands[name],
            ctx.out_dir / "logs" / f"{name}.log",
            plan.envs.get(name, {}),
            plan.warm.get(name),
            launcher,
        )
        processes.start(proc)
        placement.place(name, proc.pid)


def _rig_node(
    ctx: RunContext,
    reads: tuple[str, ...],
    plan: LaunchPlan,
    placement: DutCore,
    shadows: Sequence[str],
    processes: ProcessGroup,
    rig_faults: Sequence[RigFault],
    ack_timeout_s: float,
) -> _RigNode:
    """The rig's node, connected to the run's hub as the user `rig`: the warnings in, the
    truth out, and in lockstep the coordinator."""
    scenario = ctx.scenario
    node = Node(NodeSettings(**ctx.node(RIG)))  # batching as the processes do
    try:
        node.watch_status(placement.on_status)
        inbox = WarningInbox()
        shadow_inboxes = {name: WarningInbox() for name in shadows}
        boxes = {keys.WARNER_WARNING: inbox} | {
            keys.shadow_warning(n): box for n, box in shadow_inboxes.items()
        }
        predictions = PredictionInbox()
        for key in reads:
            if key == keys.WARNER_PREDICTION:
                node.subscribe(key, predictions.on_prediction, sends=False)
            else:
                node.subscribe(key, boxes[key].on_warning, sends=False)
        pub_signal = node.publisher(keys.TRUTH_SIGNAL)
        pub_vehicles = node.publisher(keys.TRUTH_VEHICLES)
        pub_extra = [(rsu, node.publisher(keys.truth_signal(rsu.name))) for rsu in scenario.rsus]

        def publish_truth(truth: Truth) -> None:
            pub_signal.put(truth.signal_message().to_json_bytes(), created_s=truth.t_s)
            pub_vehicles.put(truth.vehicles_message().to_json_bytes(), created_s=truth.t_s)
            for rsu, pub in pub_extra:  # another intersection's controller: its plan alone
                extra = plan_truth(rsu.signal, truth.t_s, truth.utc, rsu.name, EGO_LEG.signal_group)
                pub.put(extra.to_json_bytes(), created_s=truth.t_s)

        coordinator = None
        if ctx.mode == "lockstep":
            # a dead child is seen at once (liveliness), a frozen one once its session's lease
            # runs out (about 10 s); the timeout is for a live one that stopped answering
            coordinator = LockstepCoordinator(
                node,
                plan.lockstep,
                ack_timeout_s=ack_timeout_s,
                min_grant_s=GRANT_STEP_S,
                process_state=processes.state_of,  # stalled or dead: the OS tells
            )
            for fault in rig_faults:
                hold = fault.lockstep_hold(scenario.duration_s)
                if hold is not None:
                    coordinator.hold(plan.subject, *hold)
    except BaseException:
        node.close()
        raise
    return _RigNode(node, inbox, shadow_inboxes, predictions, publish_truth, coordinator)


def _wait_ready(
    coordinator: LockstepCoordinator,
    processes: ProcessGroup,
    observers: tuple[str, ...],
    timeout_s: float = 60.0,
    subject_timeout_s: tuple[str, float] | None = None,
) -> None:
    """Wait until every participant and observer is alive, failing early if one exits.
    `subject_timeout_s` = (name, s): that process (a command DUT) fails the run once it is
    not alive s seconds after all the others are."""
    deadline = time.monotonic() + timeout_s
    others_up: float | None = None
    while True:
        processes.check()
        try:
            coordinator.wait_ready(timeout_s=0.5, observers=observers)
            return
        except LockstepError as err:
            now = time.monotonic()
            if subject_timeout_s is not None:
                name, limit_s = subject_timeout_s
                missing = set(coordinator.participants) | set(observers)
                missing -= coordinator.alive()
                if missing == {name}:
                    others_up = now if others_up is None else others_up
                    if now - others_up > limit_s:
                        raise LockstepError(
                            f"{name} not alive {limit_s} s after the rig's processes were"
                        ) from None
            if now > deadline:
                raise LockstepError(f"{timeout_s} s after the start: {err}") from None


def _wait_alive_realtime(node: Node, processes: ProcessGroup, epoch_unix_s: float) -> None:
    """Realtime: the children must be up before t = 0 on the wall clock."""
    while time.time() < epoch_unix_s - 0.2:
        processes.check()
        time.sleep(0.05)


def _pace(target_unix_s: float) -> float:
    """Sleep until `target_unix_s`; return how late we are after waking, in ms."""
    delay = target_unix_s - time.time()
    if delay > 0.002:
        time.sleep(delay - 0.001)
    while time.time() < target_unix_s:
        pass
    return (time.time() - target_unix_s) * 1000.0


class Closing:
    """`BusSession.close` in a thread: the children exit (0.1-0.3 s, nearly all of it
    waiting) while the rig writes the run up; `codes` waits for it and re-raises what it
    raised."""

    def __init__(self, bus: BusSession) -> None:
        self._bus = bus
        self._codes: dict[str, int | None] = {}
        self._error: BaseException | None = None
        self._thread = threading.Thread(target=self._close, name="rig-close")
        self._thread.start()

    def _close(self) -> None:
        try:
            self._codes = self._bus.close()
        except BaseException as exc:  # handed to the rig's thread by `codes`
            self._error = exc

    def codes(self) -> dict[str, int | None]:
        self._thread.join()
        if self._error is not None:
            raise self._error
        return self._codes
