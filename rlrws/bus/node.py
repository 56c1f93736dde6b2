"""The node runtime every process of a run is built on.

A node owns one Zenoh session, its subscriptions, timers and publishers, a status heartbeat and
a clock. All handlers run in one thread (the one calling `run`, or the coordinator's), so a
node is deterministic in lockstep and never needs locks in its handlers.

- realtime: handlers run on arrival and timers from the wall clock; a publisher's emulated
  link delay is real: a delay thread puts each message at its `deliver_at_s`.
- lockstep: a publisher puts with `deliver_at_s` in the envelope; the node holds each
  message until a grant counts it and its clock reaches `deliver_at_s` (see `lockstep`). With
  `lockstep_batches` a node keeps what it puts on a key until it reports its sent counts
  (`take_sent`: its ack, or the coordinator's next grant message) and puts it then as one
  sample, a batch envelope (`rlrws.bus.envelope`); the rig's truth of several steps goes out
  so, before the next grant to a process that reads it (`put_held`). Nothing a grant or ack
  counts on a key its receiver reads is ever still held, and receivers unpack a batch into
  the very messages, envelopes and order that single samples would carry, so the barrier,
  the link delays and faults (drawn per message when it is put), the order and what a
  recorder writes are those of single samples; the hub and each receiver take one sample
  per key and grant instead of one per message.

A malformed sample (bad attachment) is counted and dropped, logged at a bounded rate
(`rlrws.bus.rejects.LogLimiter`); an exception in a handler is logged and counted; neither
stops the node. A node with credentials authenticates as the user
of its own name, and drops (and counts as `impostor`) a sample whose envelope names a
publisher the hub does not let put on its key (`rlrws.bus.access.Writers`).

A name is one process's on a run: before a node declares its liveliness token it asks the bus
for a token of its name under the run's prefix, and refuses to start (`NameInUseError`) if
another process holds one. Two nodes of one name started within the query's round trip of
each other can both pass; the check is for the mistake of starting a process twice.

Realtime, a subscription can bound what waits for its handler (`Backlog`): a flood then drops
the oldest messages instead of building a backlog the handler works through seconds late. The
drops are counted per key (`Node.dropped`). Lockstep ignores the bound: its barrier releases
exactly the messages a grant counts, and a handler sees every one of them.
"""

from __future__ import annotations

import contextlib
import heapq
import itertools
import logging
import math
import signal
import threading
import time
from collections import OrderedDict, deque
from collections.abc import Callable, Hashable
from dataclasses import dataclass
from datetime import datetime
from typing import Any, Literal

import zenoh
from pydantic import ConfigDict, Field, model_validator

from rlrws.bus import envelope as env_codec
from rlrws.bus import keys, thread_states
from rlrws.bus.access import CredentialsError, Writers
from rlrws.bus.clock import Clock, SimClock, Timer, WallClock
from rlrws.bus.config import MAX_PAYLOAD_BYTES, BusSettings, open_session
from rlrws.bus.envelope import Envelope, EnvelopeError
from rlrws.bus.link import LinkEmulator, LinkSettings
from rlrws.bus.lockstep import Ack, EventQueue, Grant, Missing
from rlrws.bus.rejects import LogLimiter
from rlrws.common.settings_file import StrictNumbers
from rlrws.messages.base import MessageError
from rlrws.messages.heartbeat import Heartbeat, NodeState

log = logging.getLogger(__name__)


def direct_callback(callback: Callable[[zenoh.Sample], None]) -> zenoh.handlers.Callback:
    """A subscriber callback run in Zenoh's receiving thread itself.

    By default zenoh-python hands every sample to a Python thread of its own per subscriber
    and runs the callback there: one more thread wake-up per message, on a run of 10,000
    messages on two cores. The node's callbacks only parse the envelope and queue the
    message under a lock (they never block, and never call Zenoh), which is what running in
    the network thread asks of them. Where the process keeps its receiving threads' states
    (`rlrws.bus.thread_states`), the callback does.
    """
    return zenoh.handlers.Callback(thread_states.kept(callback), indirect=False)


def keyed_by_name(
    sample: zenoh.Sample, prefix: str, key_of: Callable[[str], str], name: str
) -> bool:
    """Whether `sample` came on the key of `name` (`key_of`: e.g. `keys.node_status`): a
    control message (heartbeat, ack) names its node in its payload, and the hub lets only
    that node put on that node's key."""
    try:
        return str(sample.key_expr) == keys.full_key(prefix, key_of(name))
    except ValueError:  # not a valid node name
        return False


Handler = Callable[[bytes, Envelope], None]
TimerHandler = Callable[[float], None]
_POLL_S = 0.05
BATCH_MAX_BYTES = 16_384
"""The most bytes (payloads and attachment) a batch carries; more go in further samples, a
message bigger than this alone. Well below `MAX_PAYLOAD_BYTES`: a grant's SPaTs, BSMs or CAN
frames on a key are a few kB, and a sample near the transport's batch size can be lost on the
way (measured: a 50 kB payload from the hub's own session to a client did not arrive)."""
_MAX_CACHED_KEYS = 4096
"""The most keys a node remembers the suffix of (a run has a few dozen)."""
NAME_QUERY_TIMEOUT_S = 2.0
"""How long a starting node waits for the answer to 'is my name taken on this run?' (the hub
answers from its table at once; this bounds a hub that does not)."""


class NameInUseError(RuntimeError):
    """Another process of the run holds a node of this name (its liveliness token is there)."""


class NodeSettings(StrictNumbers):
    """Everything a node needs: who it is, where the bus is and which clock it runs on."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    name: str
    bus: BusSettings = Field(default_factory=BusSettings)
    time_mode: Literal["realtime", "lockstep"] = "realtime"
    utc_epoch: datetime | None = Field(None, description="UTC of clock time 0")
    epoch_unix_s: float = Field(0.0, ge=0, description="realtime: Unix time of clock time 0")
    heartbeat_period_s: float = Field(1.0, gt=0)
    lockstep_batches: bool = Field(
        False,
        description="lockstep: put the messages of a grant on one key as one sample (a batch "
        "envelope) when the node reports its sent counts; realtime ignores it (a message "
        "would wait for the batch). Every receiver must read batches: this project's nodes "
        "and CAN plugin do, a process speaking docs/protocol.md's single envelopes does not, "
        "so the rig sets it only in runs without one",
    )

    @model_validator(mode="after")
    def _check(self) -> NodeSettings:
        keys.check_name(self.name)
        if self.utc_epoch is not None and self.utc_epoch.utcoffset() is None:
            raise ValueError("utc_epoch must be timezone-aware (e.g. 2026-06-01T12:00:00Z)")
        return self

    def make_clock(self) -> Clock:
        """The clock of this node: simulated in lockstep, wall time otherwise."""
        if self.time_mode == "lockstep":
            return SimClock(self.utc_epoch) if self.utc_epoch else SimClock()
        return WallClock(self.utc_epoch, self.epoch_unix_s)


@dataclass(frozen=True, slots=True)
class Backlog:
    """Realtime: at most `max_messages` of a subscription's messages wait for its handler; a
    new one beyond that drops the oldest. `slot_of(payload)` names what a message is the
    latest of (None: nothing, it only queues): a newer message of the same slot replaces the
    waiting one (latest wins). Without slot_of, a full backlog loses its oldest (overflow)."""

    max_messages: int
    slot_of: Callable[[bytes], Hashable | None] | None = None

    def __post_init__(self) -> None:
        if self.max_messages < 1:
            raise ValueError(f"max_messages must be at least 1, got {self.max_messages}")


@dataclass(frozen=True, slots=True)
class Drops:
    """What a bounded subscription did not hand to its handler: `overflowed` were pushed out
    by newer messages of a full backlog (lost), `replaced` by a newer one of their slot."""

    overflowed: int = 0
    replaced: int = 0


class _Pending:
    """The messages of one bounded subscription waiting for its handler, oldest first."""

    def __init__(self, backlog: Backlog) -> None:
        self._backlog = backlog
        self._items: OrderedDict[Hashable, tuple[Any, ...]] = OrderedDict()
        self._unslotted = itertools.count()
        self.overflowed = 0
        self.replaced = 0

    def push(self, payload: bytes, item: tuple[Any, ...]) -> None:
        slot_of = self._backlog.slot_of
        slot = slot_of(payload) if slot_of is not None else None
        key: Hashable = ("slot", slot) if slot is not None else next(self._unslotted)
        if self._items.pop(key, None) is not None:
            self.replaced += 1
        self._items[key] = item
        if len(self._items) > self._backlog.max_messages:
            self._items.popitem(last=False)
            self.overflowed += 1

    def drain(self) -> list[tuple[Any, ...]]:
        items = list(self._items.values())
        self._items.clear()
        return items

    def __bool__(self) -> bool:
        return bool(self._items)


class _Subscription:
    def __init__(
        self,
        index: int,
        suffix: str,
        full: str,
        handler: Handler,
        sends: bool,
        pending: _Pending | None,
    ) -> None:
        self.index = index
        self.suffix = suffix
        self.sends = sends
        self.pending = pending
        try:
            self.key_expr = zenoh.KeyExpr(full)
        except zenoh.ZError as err:
            raise ValueError(f"invalid key expression {suffix!r}: {err}") from None
        self.handler = handler
        self._prefix = full[: len(full) - len(suffix)]
        self._cache: dict[str, bool] = {}

    def wants(self, suffix: str) -> bool:
        """True if this subscription matches the key `suffix` (cached: called per grant)."""
        hit = self._cache.get(suffix)
        if hit is None:
            hit = self._cache[suffix] = self.key_expr.intersects(
                zenoh.KeyExpr(self._prefix + suffix)
            )
        return hit


class Publisher:
    """Puts messages on one key through an optional emulated link."""

    def __init__(self, node: Node, suffix: str, link: LinkSettings | None) -> None:
        self._node = node
        self.key = suffix
        try:
            key_expr = zenoh.KeyExpr(keys.full_key(node.prefix, suffix))
        except zenoh.ZError as err:
            raise ValueError(f"invalid key {suffix!r}: {err}") from None
        self._zpub = node._session.declare_publisher(
            key_expr,
            congestion_control=zenoh.CongestionControl.BLOCK,
            reliability=zenoh.Reliability.RELIABLE,
            express=True,
        )
        self.link = LinkEmulator(link, f"{node.name}/{suffix}") if link is not None else None
        self.min_delay_s = link.min_delay_s if link is not None else 0.0
        self._seq = itertools.count()

    def put(self, payload: bytes, created_s: float | None = None) -> int:
        """Emit `payload` created at `created_s` (default: now); returns its sequence number.

        The link decides the deliveries (none if lost, two if duplicated). Each carries the
        same seq, so a receiver sees gaps for losses and repeats for duplicates.
        """
        if created_s is None:
            created_s = self._node.clock.now_s()
        if not math.isfinite(created_s):
            raise ValueError(f"created_s must be finite, got {created_s}")
        if len(payload) > MAX_PAYLOAD_BYTES:
            raise ValueError(
                f"payload of {len(payload)} bytes on {self.key} is over the bus limit of "
                f"{MAX_PAYLOAD_BYTES} bytes (one unfragmented Zenoh batch)"
            )
        seq = next(self._seq)
        deliveries = self.link.apply(payload, created_s) if self.link else [(payload, created_s)]
        for data, deliver_at_s in deliveries:
            envelope = Envelope(self._node.name, seq, created_s, deliver_at_s, self.key)
            self._node._emit(self, data, envelope)
        return seq

    def _put_now(self, payload: bytes, envelope: Envelope) -> None:
        self._zpub.put(payload, attachment=env_codec.encode(envelope))

    def _put_all(self, held: list[tuple[bytes, Envelope]]) -> None:
        """Put `held` (in the order it was emitted) in samples of at most `BATCH_MAX_BYTES`:
        a batch of several, or a single envelope for a message alone."""
        start, size = 0, 0
        for i, (payload, _envelope) in enumerate(held):
            extra = len(payload) + env_codec.batch_attachment_bytes(self._node.name, 1)
            if i > start and size + extra > BATCH_MAX_BYTES:
                self._put_batch(held[start:i])
                start, size = i, 0
            size += extra
        self._put_batch(held[start:])

    def _put_batch(self, held: list[tuple[bytes, Envelope]]) -> None:
        if len(held) == 1:
            self._put_now(*held[0])
            return
        attachment, payload = env_codec.encode_batch(
            [envelope for _, envelope in held], [data for data, _ in held]
        )
        self._zpub.put(payload, attachment=attachment)


class _Delayer(threading.Thread):
    """Realtime link delay: puts each message when the wall clock reaches its deliver_at_s.

    It sleeps on a condition until 1 ms before the target and spins (yielding) the rest, which
    keeps the delivery error well under a millisecond without burning a core.
    """

    SPIN_S = 0.001

    def __init__(self, clock: WallClock) -> None:
        super().__init__(name="bus-delayer", daemon=True)
        self._clock = clock
        self._heap: list[tuple[float, int, Publisher, bytes, Envelope]] = []
        self._cv = threading.Condition()
        self._order = itertools.count()
        self._stopped = False
        self.discarded = 0

    def schedule(self, publisher: Publisher, payload: bytes, envelope: Envelope) -> None:
        wall_s = self._clock.wall_unix_at(envelope.deliver_at_s)
        with self._cv:
            heapq.heappush(self._heap, (wall_s, next(self._order), publisher, payload, envelope))
            self._cv.notify()

    def stop(self) -> None:
        with self._cv:
            self._stopped = True
            self.discarded = len(self._heap)
            self._cv.notify()

    def run(self) -> None:
        while True:
            with self._cv:
                while not self._stopped and (
                    not self._heap or self._heap[0][0] - time.time() > self.SPIN_S
                ):
                    timeout = self._heap[0][0] - time.time() - self.SPIN_S if self._heap else None
                    self._cv.wait(timeout)
                if self._stopped:
                    return
                wall_s, _, publisher, payload, envelope = heapq.heappop(self._heap)
            while time.time() < wall_s:
                time.sleep(0)
            try:
                publisher._put_now(payload, envelope)
            except zenoh.ZError as err:  # the session is closing
                log.warning("delayed put on %s failed: %s", publisher.key, err)


class Node:
    """One process's presence on the bus. Declare subscriptions, timers and publishers, then
    `run()` (participants) or hand it to a `LockstepCoordinator` (the rig)."""

    def __init__(self, settings: NodeSettings, clock: Clock | None = None) -> None:
        self.settings = settings
        self.name = settings.name
        self.prefix = settings.bus.prefix
        self.clock = clock if clock is not None else settings.make_clock()
        self.lockstep = settings.time_mode == "lockstep"
        if self.lockstep and not isinstance(self.clock, SimClock):
            raise ValueError("a lockstep node needs a SimClock")
        if not self.lockstep and not isinstance(self.clock, WallClock):
            raise ValueError("a realtime node needs a WallClock")
        self.counters: dict[str, int] = {
            "received": 0,
            "malformed": 0,
            "foreign": 0,
            "late": 0,
            "handler_errors": 0,
            "sent": 0,
            "impostor": 0,
        }
        self._user_counters: dict[str, Any] = {}
        self._rejects_log = LogLimiter(log)  # a flood of bad samples writes a line now and then
        self._state: NodeState = "starting"
        self._reason: str | None = None
        self._ready = True
        self._status_lock = threading.Lock()
        self._writers = self._open(settings)
        self._subs: list[_Subscription] = []
        self._pub_delays: dict[str, float] = {}
        # the thread running a handler declared sends=False (its publishes are refused; other
        # threads, e.g. the realtime rig's main loop, publish as they like meanwhile)
        self._quiet_thread: int | None = None
        self._zsubs: list[zenoh.Subscriber[None]] = []
        self._timers: list[Timer] = []
        self._queue = EventQueue()
        self._inbox: deque[tuple[str, Any]] = deque()
        self._cv = threading.Condition()
        self._stop = threading.Event()
        self._started = False
        self._closed = False
        self._sent: dict[str, int] = {}
        self._sent_min_deliver_at_s = math.inf
        self._last_ack: tuple[int, bytes] | None = None
        self._pending_grant: Grant | None = None
        self._control_seq = itertools.count()
        self._control_pubs: dict[str, zenoh.Publisher] = {}  # see `_put_control`
        self._control_lock = threading.Lock()
        self._token: zenoh.LivelinessToken | None = None
        self._heartbeat: threading.Thread | None = None
        self._delayer = _Delayer(self.clock) if isinstance(self.clock, WallClock) else None
        if self._delayer is not None:  # publishers work before (or without) run()
            self._delayer.start()
        self._send_lock = threading.Lock()
        self._batching = self.lockstep and settings.lockstep_batches
        # lockstep_batches: what each publisher put since the last take_sent, in order
        self._held: dict[Publisher, list[tuple[bytes, Envelope]]] = {}
        self._suffixes: dict[str, str] = {}  # full key -> suffix, of the samples that came
        self.waiting_for: list[Missing] = []
        self._coordinated = False  # set by LockstepCoordinator: grants come from us
        self.batch_arrivals = False
        """Realtime: handle arrivals every 50 ms in one go instead of waking per message (a
        recorder, which needs no reaction time: thousands of wake-ups saved per run)."""

    def _open(self, settings: NodeSettings) -> Writers | None:
        """Open the session, authenticated as this node's name if it has credentials; the
        check of envelope names that goes with them (None without)."""
        try:
            credentials = settings.bus.load_credentials()
        except CredentialsError as err:
            raise ConnectionError(f"{self.name}: {err}") from None
        if credentials is not None and credentials.user != self.name:
            raise ConnectionError(
                f"{self.name}: the credentials file {settings.bus.credentials_file} is "
                f"user {credentials.user!r}'s: a node authenticates as its own name"
            )
        self._session = open_session(settings.bus, credentials)
        return Writers(credentials.writers) if credentials is not None else None

    # ---- declaration -------------------------------------------------------------------

    def subscribe(
        self,
        key_suffix: str,
        handler: Handler,
        sends: bool = True,
        backlog: Backlog | None = None,
    ) -> None:
        """Call `handler(payload, envelope)` for every message on keys matching `key_suffix`.

        Wildcards (`*`, `**`) are allowed. Control keys (`@clock/...`, `node/...`) are handed
        over on arrival in both modes; they are not part of the lockstep barrier. `sends`
        False promises the handler never publishes (it only updates state): a node whose
        handlers are all like that is silent between its sending timers, which lets lockstep
        run it concurrently with the rig. A publish from such a handler is refused. `backlog`
        bounds the messages waiting for the handler in realtime (None: unbounded).
        """
        self._check_not_started("subscribe")
        pending = _Pending(backlog) if backlog is not None and not self.lockstep else None
        full = keys.full_key(self.prefix, key_suffix)
        sub = _Subscription(len(self._subs), key_suffix, full, handler, sends, pending)
        self._subs.append(sub)
        self._zsubs.append(
            self._session.declare_subscriber(
                sub.key_expr, direct_callback(lambda sample, sub=sub: self._on_sample(sub, sample))
            )
        )

    def timer(
        self, period_s: float, handler: TimerHandler, phase_s: float = 0.0, sends: bool = True
    ) -> Timer:
        """Call `handler(now_s)` at phase_s + k * period_s on the node's clock (`sends`: as
        for `subscribe`); returns the timer (its `due_s`: when it fires next)."""
        self._check_not_started("timer")
        timer = Timer(period_s, handler, phase_s, sends=sends)
        self._timers.append(timer)
        if self.lockstep:
            self._queue.add_timer(timer)
        return timer

    def dropped(self) -> dict[str, Drops]:
        """Realtime: what each bounded subscription dropped so far, by its key."""
        with self._cv:
            return {
                s.suffix: Drops(s.pending.overflowed, s.pending.replaced)
                for s in self._subs
                if s.pending is not None
            }

    def _drop_counters(self) -> dict[str, int]:
        return {
            f"{what}.{key}": n
            for key, drops in self.dropped().items()
            for what, n in (("lost", drops.overflowed), ("replaced", drops.replaced))
        }

    def subscribed_to(self, key_suffix: str) -> bool:
        """Whether one of this node's subscriptions matches the key `key_suffix`."""
        return any(sub.wants(key_suffix) for sub in self._subs)

    def publisher(self, key_suffix: str, link: LinkSettings | None = None) -> Publisher:
        """A publisher on `key_suffix`, through an emulated `link` (None: no delay, no faults)."""
        if any(c in key_suffix for c in "*$?#"):
            raise ValueError(f"cannot publish on a key expression with wildcards: {key_suffix!r}")
        publisher = Publisher(self, key_suffix, link)
        delay = min(self._pub_delays.get(key_suffix, math.inf), publisher.min_delay_s)
        self._pub_delays[key_suffix] = delay
        return publisher

    def _check_not_started(self, what: str) -> None:
        if self._started:
            raise RuntimeError(f"{what}() must be called before the node starts")

    # ---- status ------------------------------------------------------------------------

    def status(self, state: NodeState, reason: str | None = None, **counters: Any) -> None:
        """Set the node's state (and why, if it is not `ok`) and counters, and publish a
        heartbeat now."""
        self._state = state
        self._reason = reason
        self._user_counters.update(counters)
        self._publish_status()

    def set_ready(self, ready: bool) -> None:
        """Whether the node can do all its work yet (`"ready"` in its heartbeat; True unless
        told otherwise). The warner says False until its core is built: the state tells how
        its outputs are, this whether it is still starting up. Safe from any thread; a
        started node publishes the change at once."""
        self._ready = ready
        if self._started:
            self._publish_status()

    def watch_status(self, callback: Callable[[Heartbeat], None]) -> None:
        """Call `callback` with every node's heartbeat, parsed, in Zenoh's receiving thread:
        it must not block. A sample that is not a Heartbeat is counted as malformed, one whose
        name is not its key's as an impostor."""

        def on_sample(sample: zenoh.Sample) -> None:
            try:
                heartbeat = Heartbeat.from_json(sample.payload.to_bytes())
            except MessageError:
                self.counters["malformed"] += 1
                return
            if not keyed_by_name(sample, self.prefix, keys.node_status, heartbeat.name):
                self.counters["impostor"] += 1  # only a node itself may put on its status key
                return
            callback(heartbeat)

        self._zsubs.append(
            self._session.declare_subscriber(
                keys.full_key(self.prefix, keys.NODE_STATUS_ALL), direct_callback(on_sample)
            )
        )

    def _publish_status(self) -> None:
        with self._status_lock:  # a heartbeat never overtakes a newer one of another thread
            heartbeat = Heartbeat(
                name=self.name,
                state=self._state,
                reason=self._reason,
                ready=self._ready,
                t_s=self.clock.now_s(),
                wall_unix_s=time.time(),
                counters={**self.counters, **self._drop_counters(), **self._user_counters},
                waiting_for=[f"{m.publisher}/{m.key} {m.have}/{m.need}" for m in self.waiting_for],
            )
            self._put_control(keys.node_status(self.name), heartbeat.to_json_bytes())

    def _put_control(self, suffix: str, payload: bytes, *, declared: bool = False) -> None:
        """Put a control message (grant, ack, status) on `suffix`. `declared`: through a
        publisher declared on the key's first use, for the lockstep keys, put several times a
        simulated second (a session's `put` resolves the key each time, at about twice the
        cost). Only for a key whose subscribers subscribe to it exactly: a declared publisher
        sends only once it knows of a matching subscriber, and the hub tells a client of the
        subscriptions within its own keys alone (`rlrws.bus.access`), not of wider ones (the
        rig's `node/*/status`)."""
        now_s = self.clock.now_s()
        envelope = Envelope(self.name, next(self._control_seq), now_s, now_s, suffix)
        attachment = env_codec.encode(envelope)
        with contextlib.suppress(zenoh.ZError):  # the session is closing
            if declared:
                self._control_publisher(suffix).put(payload, attachment=attachment)
            else:
                self._session.put(
                    keys.full_key(self.prefix, suffix),
                    payload,
                    attachment=attachment,
                    congestion_control=zenoh.CongestionControl.BLOCK,
                    express=True,
                )

    def _control_publisher(self, suffix: str) -> zenoh.Publisher:
        with self._control_lock:
            publisher = self._control_pubs.get(suffix)
            if publisher is None:
                publisher = self._session.declare_publisher(
                    keys.full_key(self.prefix, suffix),
                    congestion_control=zenoh.CongestionControl.BLOCK,
                    express=True,
                )
                self._control_pubs[suffix] = publisher
            return publisher

    def _heartbeat_loop(self) -> None:
        while not self._stop.wait(self.settings.heartbeat_period_s):
            self._publish_status()

    # ---- lifecycle ---------------------------------------------------------------------

    def start(self) -> None:
        """Start timers, the heartbeat and the liveliness token (run() calls it).
        NameInUseError, with nothing started, if the run has a node of this name already."""
        if self._started:
            return
        self._check_name_free()
        self._started = True
        if self.lockstep and not self._coordinated:
            for key in (keys.CLOCK_GRANT, keys.clock_grant(self.name)):
                self._zsubs.append(
                    self._session.declare_subscriber(
                        keys.full_key(self.prefix, key), direct_callback(self._on_grant_sample)
                    )
                )
        now_s = self.clock.now_s()
        for timer in self._timers:
            timer.start_at(now_s)
        self._token = self._session.liveliness().declare_token(
            keys.full_key(self.prefix, keys.node_alive(self.name))
        )
        self._heartbeat = threading.Thread(
            target=self._heartbeat_loop, name="bus-heartbeat", daemon=True
        )
        self._heartbeat.start()
        self.status("ok")

    def _check_name_free(self) -> None:
        alive = keys.full_key(self.prefix, keys.node_alive(self.name))
        replies = self._session.liveliness().get(alive, timeout=NAME_QUERY_TIMEOUT_S)
        if any(reply.ok is not None for reply in replies):
            raise NameInUseError(
                f"a node named {self.name!r} is already on run {self.settings.bus.run_id!r} "
                f"(its liveliness token {alive} is there): each process of a run needs a name "
                "of its own"
            )

    def stop(self) -> None:
        """Ask `run()` to return; safe from any thread and from a signal handler."""
        self._stop.set()
        with self._cv:
            self._cv.notify_all()

    @property
    def stopping(self) -> bool:
        return self._stop.is_set()

    def run(self, linger_s: float = 0.0) -> None:
        """Process messages and timers until SIGTERM/SIGINT or `stop()`, then close.

        `linger_s` > 0 (realtime): after the stop, go on handling messages until none came for
        that long (at most 2 s), so a recorder stopped after the others keeps what was still
        in flight to it."""
        previous = {}
        if threading.current_thread() is threading.main_thread():
            for sig in (signal.SIGTERM, signal.SIGINT):
                previous[sig] = signal.signal(sig, lambda *_: self.stop())
        try:
            self.start()
            if self.lockstep:
                self._run_lockstep()
            else:
                self._run_realtime()
                if linger_s > 0:
                    self._linger(linger_s)
        finally:
            self.close()
            for sig, handler in previous.items():
                signal.signal(sig, handler)

    def close(self) -> None:
        """Say `stopping`, drop the liveliness token and close the session (well under 2 s)."""
        if self._closed:
            return
        self._closed = True
        self._stop.set()
        if self._delayer is not None and self._delayer.is_alive():
            self._delayer.stop()
            self._delayer.join(1.0)
            self.counters["discarded_on_stop"] = self._delayer.discarded
        if self._heartbeat is not None:
            self._heartbeat.join(0.5)
        with self._send_lock:
            held, self._held = self._held, {}
        with contextlib.suppress(zenoh.ZError):
            self._put_held(held)  # put but not counted yet: it goes out as it would have
        if self._started:
            self._state = "stopping"
            self._publish_status()
        if self._token is not None:
            self._token.undeclare()
        for zsub in self._zsubs:
            zsub.undeclare()
        self._session.close()

    def __enter__(self) -> Node:
        return self

    def __exit__(self, *_exc: object) -> None:
        self.close()

    # ---- receiving ---------------------------------------------------------------------

    def _suffix_of(self, key: str) -> str:
        suffix = self._suffixes.get(key)
        if suffix is None:
            suffix = keys.suffix_of(self.prefix, key)
            if len(self._suffixes) < _MAX_CACHED_KEYS:
                self._suffixes[key] = suffix
        return suffix

    def _on_sample(self, sub: _Subscription, sample: zenoh.Sample) -> None:
        """Zenoh callback thread: parse and queue, never raise. A batch is queued whole, as
        the messages it carries, or (malformed) not at all."""
        try:
            suffix = self._suffix_of(str(sample.key_expr))
            attachment = sample.attachment.to_bytes() if sample.attachment is not None else None
            # arrived_s: lockstep data gets its own on release
            messages = env_codec.decode_sample(
                attachment, sample.payload.to_bytes(), suffix, self.clock.now_s()
            )
        except (EnvelopeError, ValueError) as err:
            self.counters["malformed"] += 1
            self._rejects_log.warning(
                "malformed",
                "%s: dropped malformed sample on %s: %s",
                self.name,
                sample.key_expr,
                err,
            )
            return
        publisher = messages[0][0].publisher  # a batch is one publisher's
        if publisher == self.name:
            return  # a node never hears itself (as on CAN): no zero-delay loop back into it
        if self._writers is not None and not self._writers.allows(suffix, publisher):
            self.counters["impostor"] += 1
            self._rejects_log.warning(
                "impostor",
                "%s: dropped a sample on %s claiming publisher %r, who may not put on it",
                self.name,
                suffix,
                publisher,
            )
            return
        items = [(sub, payload, envelope) for envelope, payload in messages]
        if keys.is_control(suffix):
            self._push("control", items)
        elif sub.pending is not None:
            with self._cv:
                for item in items:
                    sub.pending.push(item[1], item)
                if not self.batch_arrivals:
                    self._cv.notify()
        else:
            self._push("data", items)

    def _on_grant_sample(self, sample: zenoh.Sample) -> None:
        try:
            grant = Grant.from_json(sample.payload.to_bytes())
        except ValueError as err:
            self.counters["malformed"] += 1
            self._rejects_log.warning("malformed grant", "%s: dropped %s", self.name, err)
            return
        self._push("grant", [grant])

    def _push(self, kind: str, items: list[Any]) -> None:
        with self._cv:
            self._inbox.extend((kind, item) for item in items)
            # In lockstep a data message only matters at the next grant: waking the node for
            # each one cost a context switch per message. It wakes for grants, control
            # messages, and data while a grant waits for messages still in flight; in
            # realtime for every message unless it batches arrivals.
            realtime_wake = not self.lockstep and not self.batch_arrivals
            if kind != "data" or self.waiting_for or realtime_wake:
                self._cv.notify()

    def _take(self, timeout_s: float | None) -> list[tuple[str, Any]]:
        with self._cv:
            if not self._has_arrivals() and not self._stop.is_set():
                self._cv.wait(timeout_s)
            return self._drain_locked()

    def _has_arrivals(self) -> bool:
        return bool(self._inbox) or any(s.pending for s in self._subs if s.pending is not None)

    def _drain_locked(self) -> list[tuple[str, Any]]:
        """Everything that arrived: the inbox in order, then each bounded subscription's."""
        items = list(self._inbox)
        self._inbox.clear()
        for sub in self._subs:
            if sub.pending:
                items.extend(("data", item) for item in sub.pending.drain())
        return items

    def _call(self, sub: _Subscription, payload: bytes, envelope: Envelope) -> None:
        self.counters["received"] += 1
        self._quiet_thread = None if sub.sends else threading.get_ident()
        try:
            sub.handler(payload, envelope)
        except Exception:  # a bad message must not take the process down
            self.counters["handler_errors"] += 1
            log.exception("%s: handler for %s failed", self.name, envelope.key)
        finally:
            self._quiet_thread = None

    def _fire(self, timer: Timer, now_s: float) -> None:
        self._quiet_thread = None if timer.sends else threading.get_ident()
        try:
            timer.handler(now_s)
        except Exception:
            self.counters["handler_errors"] += 1
            log.exception("%s: timer handler failed", self.name)
        finally:
            self._quiet_thread = None

    # ---- sending -----------------------------------------------------------------------

    def _emit(self, publisher: Publisher, payload: bytes, envelope: Envelope) -> None:
        if self._quiet_thread == threading.get_ident():
            raise RuntimeError(
                f"{self.name}: a handler declared sends=False published on {publisher.key}"
            )
        with self._send_lock:
            self._sent[publisher.key] = self._sent.get(publisher.key, 0) + 1
            self._sent_min_deliver_at_s = min(self._sent_min_deliver_at_s, envelope.deliver_at_s)
            self.counters["sent"] += 1
            if self._batching:
                self._held.setdefault(publisher, []).append((payload, envelope))
                return
        if self._delayer is not None and envelope.deliver_at_s > self.clock.now_s():
            self._delayer.schedule(publisher, payload, envelope)
        else:
            publisher._put_now(payload, envelope)

    def take_sent(self) -> tuple[dict[str, int], float]:
        """Cumulative sent counts per key, and the earliest deliver_at_s since the last call.
        With `lockstep_batches`, what these counts hold is put first: a batch per key."""
        with self._send_lock:
            sent, earliest = dict(self._sent), self._sent_min_deliver_at_s
            self._sent_min_deliver_at_s = math.inf
            held, self._held = self._held, {}
        self._put_held(held)
        return sent, earliest

    def sent_counts(self) -> dict[str, int]:
        """Cumulative sent counts per key, leaving what is held where it is (the coordinator:
        its counts go out in grants, each preceded by `put_held`)."""
        with self._send_lock:
            return dict(self._sent)

    def put_held(self, wanted: Callable[[str], bool]) -> None:
        """Put what is held on the keys `wanted` says yes to, a batch per key: before a grant
        whose receiver reads only those keys of this node (it releases no other key's
        messages, whatever their counts), so the rest waits for a grant that needs it."""
        with self._send_lock:
            held = {pub: sent for pub, sent in self._held.items() if wanted(pub.key)}
            for publisher in held:
                del self._held[publisher]
        self._put_held(held)

    def _put_held(self, held: dict[Publisher, list[tuple[bytes, Envelope]]]) -> None:
        for publisher, messages in held.items():
            publisher._put_all(messages)

    # ---- realtime ----------------------------------------------------------------------

    def _run_realtime(self) -> None:
        while not self._stop.is_set():
            now_s = self.clock.now_s()
            next_s = min((t.due_s for t in self._timers), default=math.inf)
            for kind, item in self._take(min(max(next_s - now_s, 0.0), _POLL_S)):
                if kind in ("data", "control"):
                    self._call(*item)
            now_s = self.clock.now_s()
            for timer in self._timers:
                if timer.due_s <= now_s:
                    self._fire(timer, timer.due_s)
                    timer.fired()
                    if timer.due_s < now_s:  # overran whole periods: skip them, do not burst
                        self.counters["timer_overruns"] = self.counters.get("timer_overruns", 0) + 1
                        timer.start_at(now_s)

    def _linger(self, quiet_s: float, max_s: float = 2.0) -> None:
        deadline = time.monotonic() + max_s
        while time.monotonic() < deadline:
            with self._cv:
                if not self._has_arrivals():
                    self._cv.wait(quiet_s)
                items = self._drain_locked()
            if not items:
                return
            for kind, item in items:
                if kind in ("data", "control"):
                    self._call(*item)

    # ---- lockstep participant ---------------------------------------------------------

    def _run_lockstep(self) -> None:
        while not self._stop.is_set():
            self.pump(_POLL_S)
            grant = self._pending_grant
            if grant is None:
                continue
            if self.process_grant(grant):
                self._pending_grant = None
                sent, earliest = self.take_sent()
                ack = Ack(
                    self.name,
                    grant.seq,
                    sent,
                    self._queue.next_event_s(),
                    earliest,
                    tuple(sub.suffix for sub in self._subs),
                    dict(self._pub_delays),
                    min((t.due_s for t in self._timers if t.sends), default=math.inf),
                    not any(sub.sends for sub in self._subs),
                )
                self._last_ack = (grant.seq, ack.to_json())
                self._put_control(keys.clock_ack(self.name), self._last_ack[1], declared=True)

    def pump(self, timeout_s: float | None) -> None:
        """Move arrivals into the event queue and hand over control messages (lockstep)."""
        for kind, item in self._take(timeout_s):
            if kind == "data":
                sub, payload, envelope = item
                self._queue.add(sub.index, envelope, payload)
            elif kind == "control":
                self._call(*item)
            elif kind == "grant":
                self._on_grant(item)

    def _on_grant(self, grant: Grant) -> None:
        if not grant.addressed_to(self.name):
            return
        if self._last_ack is not None and grant.seq <= self._last_ack[0]:
            if grant.seq == self._last_ack[0]:  # the coordinator did not get our ack: resend
                self._put_control(keys.clock_ack(self.name), self._last_ack[1], declared=True)
            return
        self._pending_grant = grant

    def process_grant(self, grant: Grant) -> bool:
        """Release what `grant` counts; if all of it is here, run events up to grant.t_s.

        Returns False while counted messages are still in flight (call again after `pump`).
        """
        others = {pub: n for pub, n in grant.counts.items() if pub != self.name}
        self.waiting_for = self._queue.release(others, [s.wants for s in self._subs])
        self.counters["foreign"] = self._queue.foreign_dropped
        if self.waiting_for:
            return False
        clock = self.clock
        assert isinstance(clock, SimClock)
        hold = grant.hold_until_s
        if hold is not None and clock.now_s() < hold:
            clock.advance_to(hold)  # held: what fell due meanwhile runs at the hold's end
        for event in self._queue.pop_due(grant.t_s):
            if isinstance(event, Timer) and hold is not None and event.due_s < hold:
                self._fire(event, clock.now_s())  # its ticks in the hold: once, at its end
                while event.due_s < hold:
                    event.fired()
            elif isinstance(event, Timer):
                clock.advance_to(event.due_s)
                self._fire(event, event.due_s)
                event.fired()
            else:
                if event.t_s < clock.now_s():
                    self.counters["late"] += 1
                clock.advance_to(max(event.t_s, clock.now_s()))
                envelope = event.envelope.arrived_at(clock.now_s())
                self._call(self._subs[event.stream], event.payload, envelope)
        clock.advance_to(max(grant.t_s, clock.now_s()))
        return True

    def next_event_s(self) -> float:
        """The earliest pending event of this node (lockstep)."""
        return self._queue.next_event_s()
