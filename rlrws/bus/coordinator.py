"""The rig's side of lockstep: grants simulated time to the participants, exactly.

Until every participant has acked once (and whenever the zero-delay links form a cycle) rounds
go event by event: each grants t = min(T, earliest pending event of the run) to all with the
sent counts of every participant and waits for all acks. An event can only cause events at or
after its own time, so this never lets a node pass a time at which a message could still
arrive for it. Rounds at the same time repeat (superdense time) while a hop relays with zero
delay. Once the links are known, a participant sits out a round at t while one that can still
send it something due at t (zero-delay upstream, not on a cycle with it) has work at t: it
handles the instant's inputs before its own timers of the instant, exactly as in the pipeline,
so both give the same outputs.

Once the graph is known the coordinator runs the participants as a pipeline (conservative
parallel simulation with lookahead). Each participant q may be granted any t up to the bound
of each of its upstream participants u, the time up to which every message u will ever send
to q has been counted:

- u acked time d_u: what it sends from then on is created after d_u, so it arrives after
  d_u + delay(u->q), the least delay of u's links to q;
- u is quiet (no message handler publishes) and its next sending timer is due at n_u: it sends
  nothing created before n_u, so nothing from it arrives before n_u + delay(u->q) (the bound
  is the float just below, `just_before`);
- the rig itself: after `advance_to(T)` it publishes only messages created after T.

Grants go out without waiting for the acks, so the RSU, the OBU and the warner work at the
same time as each other and as SUMO; `advance_to(T)` waits only until the rig's own inputs up to
T are complete (the warner is quiet between its timers, so the rig waits for it once per
prediction period), or, with `sync`, until every participant has finished T. A participant
is granted only once its bound has moved `min_grant_s` past its last grant, unless the rig
waits for it (its inputs depend on it, directly or through others); one whose bound an
upstream's outstanding grant will move waits for that ack: fewer rounds, each covering more;
what the participants compute is the same.

A participant that stops answering is named for what it is. Its liveliness token also goes
when the process is frozen (SIGSTOP, a debugger, a machine that stops scheduling it): Zenoh's
router drops a session that answers no keep-alive within its lease (10 s), exactly as for a
process that died. So before it names the cause the coordinator asks the OS through the
caller's `process_state` (the rig knows its children's pids): a process still there is
`stalled` (NodeStalledError, naming the grant it has not answered and for how long), one
that exited `died` (NodeDiedError). A grant unanswered for `ack_timeout_s` by a participant
that is still alive is a stall too (AckTimeoutError).
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Callable, Sequence
from enum import StrEnum

import zenoh

from rlrws.bus import keys
from rlrws.bus.lockstep import Ack, Counts, Grant, LockstepError
from rlrws.bus.node import Node, direct_callback, keyed_by_name
from rlrws.messages.heartbeat import Heartbeat

MAX_ROUNDS_PER_INSTANT = 10_000


def just_before(t_s: float) -> float:
    """The latest time before `t_s` (the float just below it; infinities stay): the bound of a
    publisher that sends nothing created before `t_s` over a link of least delay d, at t_s + d.

    Exact, not `t_s - 1 ns`: a message created at c >= t_s arrives at c + delay >= t_s + d in
    floating point too (rounding is monotonic, and every delivery's delay is at least the
    link's `min_delay_s`, as computed), so nothing can arrive in between. A margin would make
    the rig wait at a step t for a timer due one ulp after it (0.2 * 51 = 10.200000000000001),
    and again at the next step, where the timer has run."""
    return t_s if math.isinf(t_s) else math.nextafter(t_s, -math.inf)


EXIT_GRACE_S = 2.0
"""A process whose liveliness token went while it still runs may be on its way out (a node
closes its session before the process exits): it has this long to exit before it is named
stalled."""


class ProcessState(StrEnum):
    """What the OS says of a participant's process (`LockstepCoordinator.process_state`)."""

    RUNNING = "running"
    """There, and not stopped (running, sleeping, in I/O)."""
    STOPPED = "stopped"
    """Stopped by a signal (SIGSTOP, SIGTSTP) or a debugger: frozen, not dead."""
    EXITED = "exited"
    UNKNOWN = "unknown"
    """Not a process the caller knows (e.g. a node in a thread), or no way to tell."""


ProcessProbe = Callable[[str], ProcessState]


class NodeDiedError(LockstepError):
    """A participant's liveliness token went away and its process is gone (or unknown)."""


class NodeStalledError(LockstepError):
    """A participant that is still there stopped answering: frozen, or alive but not acking."""


class AckTimeoutError(NodeStalledError):
    """A participant did not ack a grant within `ack_timeout_s`."""


_THERE = (ProcessState.RUNNING, ProcessState.STOPPED)


class LockstepCoordinator:
    """Drives a lockstep run from the rig's node (which must be in lockstep mode)."""

    def __init__(
        self,
        node: Node,
        participants: Sequence[str],
        ack_timeout_s: float = 10.0,
        resend_period_s: float = 1.0,
        max_lag_s: float = 2.0,
        min_grant_s: float = 0.0,
        process_state: ProcessProbe | None = None,
    ) -> None:
        if not node.lockstep:
            raise ValueError("the coordinator's node must have time_mode='lockstep'")
        if node.name in participants:
            raise ValueError(f"the coordinator {node.name!r} cannot be its own participant")
        self.node = node
        self.participants = tuple(keys.check_name(p) for p in participants)
        self.ack_timeout_s = ack_timeout_s
        self.resend_period_s = resend_period_s
        self.max_lag_s = max_lag_s
        """How far (simulated) a participant may fall behind the rig before the rig waits."""
        self.min_grant_s = min_grant_s
        """While the rig need not wait, a participant is granted only once its bound has moved
        this far past its last grant (0: at every call): fewer rounds, each covering more."""
        self.process_state: ProcessProbe = process_state or (lambda _name: ProcessState.UNKNOWN)
        """The OS's word on a participant's process, asked before a stall or a death is named
        (default: unknown, and a participant whose liveliness went is named dead)."""
        self.rounds = 0
        """Grant messages sent (a round to several participants counts once)."""
        self._cv = threading.Condition()
        self._acks: dict[str, Ack] = {}
        self._sent: dict[str, dict[str, int]] = {p: {} for p in self.participants}
        self._alive: set[str] = set()
        self._died: set[str] = set()
        self._seq = 0
        self._next_s = node.clock.now_s()
        # Per participant: its next pending event (-inf until its first ack: it is in every
        # round until then), the counts of the last grant it took part in, and what its data
        # subscriptions match, so a round goes only to those with something to do.
        self._next_of: dict[str, float] = {p: -math.inf for p in self.participants}
        self._seen: dict[str, Counts] = {p: {} for p in self.participants}
        self._subs_of: dict[str, tuple[zenoh.KeyExpr, ...] | None] = {
            p: None for p in self.participants
        }
        self._match: dict[tuple[str, str], bool] = {}
        self._pubs_of: dict[str, dict[str, float]] = {p: {} for p in self.participants}
        self._status: dict[str, Heartbeat] = {}
        # The pipeline: the upstream links of each participant, what it has finished, what it
        # was granted, its next sending time if it is quiet, and the grants still unacked.
        self._graph: dict[str, dict[str, float]] | None = None  # {} once a cycle was found
        self._done_s: dict[str, float] = {p: -math.inf for p in self.participants}
        self._granted_s: dict[str, float] = {p: -math.inf for p in self.participants}
        self._quiet_until: dict[str, float] = {p: -math.inf for p in self.participants}
        # seq -> (granted time, payload, monotonic time it was first sent)
        self._outstanding: dict[str, dict[int, tuple[float, bytes, float]]] = {
            p: {} for p in self.participants
        }
        self._round_open: tuple[Grant, float] | None = None  # an event-by-event round's, and when
        self._order: tuple[str, ...] = ()  # participants, upstream before downstream
        self._upstream: dict[str, tuple[str, ...]] = {}  # the participants each one hears
        self._rig_upstream: dict[str, float] = {}  # whom the rig's node hears, least delay
        self._before: dict[str, frozenset[str]] | None = None  # see _instant_upstream
        self._inbox: list[Ack] = []
        self._holds: dict[str, list[tuple[float, float]]] = {}  # see `hold`
        self._rig_bound_s = -math.inf
        self._resent_at = 0.0
        session = node._session
        self._subs = [
            *(
                session.declare_subscriber(
                    keys.full_key(node.prefix, keys.clock_ack(p)), direct_callback(self._on_ack)
                )
                for p in self.participants
            ),
            session.liveliness().declare_subscriber(
                keys.full_key(node.prefix, keys.NODE_ALIVE_ALL), self._on_alive, history=True
            ),
        ]
        node.watch_status(self._on_status)
        node._coordinated = True
        node.start()

    def hold(self, name: str, start_s: float, end_s: float) -> None:
        """Hold `name`'s clock from `start_s` to `end_s` (a stalled process, the rig's
        `warner-stall`): it is granted up to `start_s`, then not until the others may pass
        `end_s`; that grant makes its clock jump to `end_s` first, so what fell due in between
        (messages, timer ticks) runs at `end_s`, late. Meanwhile it counts as sending nothing
        created before `end_s`. Holds apply in the pipeline (once the links are known)."""
        if name not in self.participants:
            raise ValueError(f"no participant {name!r} to hold")
        if not start_s < end_s < math.inf:
            raise ValueError(f"a hold needs start_s < end_s < inf, got {start_s}, {end_s}")
        self._holds.setdefault(name, []).append((start_s, end_s))
        self._holds[name].sort()

    # ---- callbacks (Zenoh threads) --------------------------------------------------------

    def _on_ack(self, sample: zenoh.Sample) -> None:
        try:
            ack = Ack.from_json(sample.payload.to_bytes())
        except ValueError:
            self.node.counters["malformed"] += 1
            return
        if not keyed_by_name(sample, self.node.prefix, keys.clock_ack, ack.name):
            # the hub lets a node put only on its own ack key: an ack naming another is forged
            self.node.counters["impostor"] += 1
            return
        with self._cv:
            if ack.name in self._sent:
                self._inbox.append(ack)
                self._cv.notify_all()

    def _on_alive(self, sample: zenoh.Sample) -> None:
        parts = str(sample.key_expr).split("/")
        name = parts[-2] if len(parts) >= 2 else ""
        with self._cv:
            if sample.kind == zenoh.SampleKind.PUT:
                self._alive.add(name)
            else:
                self._alive.discard(name)
                if name in self._sent:
                    self._died.add(name)
            self._cv.notify_all()

    def alive(self) -> frozenset[str]:
        """The nodes whose liveliness token is up now."""
        with self._cv:
            return frozenset(self._alive)

    def _on_status(self, heartbeat: Heartbeat) -> None:
        self._status[heartbeat.name] = heartbeat

    # ---- driving --------------------------------------------------------------------------

    def wait_ready(self, timeout_s: float = 30.0, observers: Sequence[str] = ()) -> None:
        """Block until every participant (and every named observer, a node outside the
        barrier such as a recorder) is alive; LockstepError naming those that are not."""
        deadline = time.monotonic() + timeout_s
        wanted = set(self.participants) | set(observers)
        with self._cv:
            while not wanted <= self._alive:
                left = deadline - time.monotonic()
                if left <= 0:
                    missing = sorted(wanted - self._alive)
                    raise LockstepError(f"participants not alive after {timeout_s} s: {missing}")
                self._cv.wait(min(left, 0.1))

    def advance_to(self, t_s: float, sync: bool = True) -> None:
        """Run the system up to simulated time `t_s` (inclusive), exactly.

        On return the rig's node has run every message delivered to it up to t_s. With
        `sync` every participant has also finished t_s; without, participants the rig does
        not hear from by t_s may still be working on it (they get their grants as their
        inputs complete, here or in a later call). Afterwards the caller publishes only
        messages created after t_s.
        """
        clock = self.node.clock
        if t_s < clock.now_s():
            raise ValueError(f"cannot advance to {t_s}: the run is already at {clock.now_s()}")
        graph = self._dependencies()
        if graph is None:
            self._event_by_event(t_s)
        else:
            self._pipeline(t_s, graph, sync)

    def dependency_graph(self) -> dict[str, dict[str, float]] | None:
        """Upstream participants of each participant with the least link delay from each
        (None: not known yet, or a zero-delay cycle: rounds go event by event)."""
        return self._dependencies()

    def _event_by_event(self, t_s: float) -> None:
        clock = self.node.clock
        done_at, same = math.nan, 0
        while True:
            own_sent, own_earliest = self.node.take_sent()
            self._next_s = min(self._next_s, own_earliest)
            pending_s = min(self._next_s, self.node.next_event_s())
            if done_at == t_s and pending_s > t_s:
                return
            grant_t = max(min(t_s, pending_s), clock.now_s())
            same = same + 1 if grant_t == done_at else 0
            if same > MAX_ROUNDS_PER_INSTANT:
                raise LockstepError(
                    f"more than {MAX_ROUNDS_PER_INSTANT} rounds at t={grant_t}: some nodes keep "
                    "relaying messages with zero delay to each other"
                )
            self._next_s = self._round(grant_t, own_sent)
            done_at = grant_t

    # ---- the pipeline ---------------------------------------------------------------------

    def _pipeline(self, t_s: float, graph: dict[str, dict[str, float]], sync: bool) -> None:
        """Grant every participant as far as its upstream bounds allow (never beyond t_s),
        waiting for acks only until the rig's own inputs up to t_s are complete (and, with
        `sync`, every participant has finished t_s)."""
        self._rig_bound_s = t_s
        own_upstream = self._rig_upstream
        start = time.monotonic()
        while True:
            with self._cv:
                self._check_alive(t_s)
                acks, self._inbox = self._inbox, []
            progressed = self._take_acks(acks)
            rig_ready = all(self._bound(u, d) >= t_s for u, d in own_upstream.items())
            lag_ok = all(self._done_or_held_s(p) >= t_s - self.max_lag_s for p in self._done_s)
            if rig_ready and lag_ok and (not sync or self._all_done(t_s)):
                self._issue_grants(t_s, graph, frozenset())
                break
            everyone = frozenset(self.participants)
            eager = self._wanted(t_s, graph) if lag_ok and not sync else everyone
            moved = self._issue_grants(t_s, graph, eager)
            if not moved and eager != everyone and not any(self._outstanding.values()):
                moved = self._issue_grants(t_s, graph, everyone)  # what `_wanted` missed
            progressed |= moved
            if progressed:
                start = time.monotonic()
            self._wait_for_acks(start, t_s)
        counts = self._counts(self.node.sent_counts())  # a grant to itself: nothing put
        grant = Grant(self._seq, t_s, counts, ())
        while not self.node.process_grant(grant):
            self.node.pump(0.01)

    def _take_acks(self, acks: list[Ack]) -> bool:
        progressed = False
        for ack in acks:
            pending = self._outstanding[ack.name]
            if ack.seq not in pending:
                continue  # a repeat of an ack already taken
            t_s, _payload, _sent_at = pending[ack.seq]
            for seq in [s for s in pending if s <= ack.seq]:
                del pending[seq]  # the node skipped to the newest grant it had
            self._done_s[ack.name] = max(self._done_s[ack.name], t_s)
            self._sent[ack.name] = ack.sent
            self._next_of[ack.name] = ack.next_event_s
            self._quiet_until[ack.name] = ack.next_send_s if ack.quiet else -math.inf
            progressed = True
        return progressed

    def _wanted(self, t_s: float, graph: dict[str, dict[str, float]]) -> frozenset[str]:
        """The participants the rig waits for at t_s: those upstream of it whose bound is
        short of t_s, and, transitively, those upstream of these whose bound is short of what
        these must reach (an upstream whose quiet bound already covers it is not waited
        for: it gets its grant when its bound has moved `min_grant_s`, or when it is waited
        for later)."""
        reach = {u: t_s - d for u, d in self._rig_upstream.items() if self._bound(u, d) < t_s}
        for name in reversed(self._order):  # downstream first
            if name in reach:
                for u, d in graph[name].items():
                    if u in self._done_s and self._bound(u, d) < reach[name]:
                        reach[u] = max(reach.get(u, -math.inf), reach[name] - d)
        return frozenset(reach)

    def _issue_grants(
        self, t_s: float, graph: dict[str, dict[str, float]], eager: frozenset[str]
    ) -> bool:
        """Grant each participant the furthest time its inputs are complete for; one that
        has nothing due and nothing new to hear by then is done there without a message.
        A participant not in `eager` (one the rig does not wait for) is granted only once
        its bound has moved `min_grant_s` past its last grant. A bound short of t_s waits
        while an upstream participant has a grant outstanding: its ack moves the bound (the
        participant would otherwise get a grant up to the upstream's old bound and another
        right after)."""
        progressed = False
        counts: Counts | None = None  # as of now: the acks taken and the rig's own sends
        for name in self._order:
            bound = min([t_s, *(self._bound(u, d) for u, d in graph[name].items())])
            bound, hold_until = self._held(name, bound)
            # strictly past the last grant: a bound that excludes its end (1 ns in, below a
            # quiet upstream's next send) is followed by one that includes it
            step = 0.0 if name in eager else self.min_grant_s
            if bound <= self._granted_s[name] + step:
                continue
            if bound < t_s and any(self._outstanding[u] for u in self._upstream[name]):
                continue  # the ack upstream raises this bound: one grant then, not two
            if counts is None:
                counts = self._counts(self.node.sent_counts())
            idle = not self._outstanding[name] and not self._needs_round(name, bound, counts)
            self._granted_s[name] = bound
            progressed = True
            if hold_until is not None:
                self._holds[name].pop(0)
            elif idle:
                self._done_s[name] = bound
                continue
            # what the counts hold of the rig's own on the keys it reads goes out before them
            self.node.put_held(lambda key, name=name: self._subscribed(name, key))
            self._seq += 1
            grant = Grant(self._seq, bound, counts, (name,), hold_until)
            payload = grant.to_json()
            self._outstanding[name][self._seq] = (bound, payload, time.monotonic())
            self._seen[name] = counts
            self.node._put_control(keys.clock_grant(name), payload, declared=True)
            self.rounds += 1
        return progressed

    def _held(self, name: str, bound: float) -> tuple[float, float | None]:
        """`bound` capped at the start of `name`'s next hold while it cannot pass its end, and
        the hold's end when this grant passes it (None: no hold to apply)."""
        holds = self._holds.get(name)
        if not holds:
            return bound, None
        start_s, end_s = holds[0]
        if bound <= start_s:
            return bound, None
        if bound < end_s:
            return start_s, None
        return bound, end_s

    def _bound(self, upstream: str, delay_s: float) -> float:
        """Up to when everything `upstream` will send (with at least `delay_s`) is counted."""
        if upstream == self.node.name:
            return self._rig_bound_s + delay_s
        done = self._done_s[upstream] + delay_s
        quiet = just_before(self._quiet_until[upstream] + delay_s)
        held = self._done_or_held_s(upstream)
        if held > self._done_s[upstream]:  # held: it sends nothing created before the end
            return max(done, quiet, just_before(held + delay_s))
        return max(done, quiet)

    def _done_or_held_s(self, name: str) -> float:
        """What `name` has finished, or the end of the hold it waits in (nothing of it can
        happen before)."""
        done = self._done_s[name]
        holds = self._holds.get(name)
        if holds and done >= holds[0][0]:
            return max(done, holds[0][1])
        return done

    def _all_done(self, t_s: float) -> bool:
        return all(done >= t_s for done in self._done_s.values())

    def _wait_for_acks(self, since: float, t_s: float) -> None:
        with self._cv:
            if self._inbox or self._died:
                return
            now = time.monotonic()
            if now - since > self.ack_timeout_s:
                late = [p for p in self.participants if self._outstanding[p]]
                raise self._timeout_error(late)
            self._cv.wait(min(self.resend_period_s, 0.1))
            now = time.monotonic()
            if self._inbox or min(now - since, now - self._resent_at) < self.resend_period_s:
                return
            self._resent_at = now  # a node may have missed its grant (e.g. just subscribed)
            for name, pending in self._outstanding.items():
                if pending:
                    self.node._put_control(
                        keys.clock_grant(name), pending[max(pending)][1], declared=True
                    )

    def _counts(self, own_sent: dict[str, int]) -> Counts:
        with self._cv:
            counts: Counts = {name: dict(sent) for name, sent in self._sent.items()}
        counts[self.node.name] = own_sent
        return counts

    def _upstream_of_rig(self) -> dict[str, float]:
        """The participants the rig's node hears, with their least link delay to it."""
        return {
            p: min(d for key, d in self._pubs_of[p].items() if self.node.subscribed_to(key))
            for p in self.participants
            if any(self.node.subscribed_to(key) for key in self._pubs_of[p])
        }

    def _links(self) -> dict[str, dict[str, float]]:
        """Who hears whom: each participant's upstream (the rig's node included) with the
        least link delay from each (every participant has acked once)."""
        graph: dict[str, dict[str, float]] = {}
        for p in self.participants:
            upstream = {self.node.name: 0.0}
            for q in self.participants:
                delays = [d for key, d in self._pubs_of[q].items() if self._subscribed(p, key)]
                if q != p and delays:
                    upstream[q] = min(delays)
            graph[p] = upstream
        return graph

    def _dependencies(self) -> dict[str, dict[str, float]] | None:
        """Who hears whom (upstream -> least link delay), or None while some participant
        has not acked yet or the zero-delay links have a cycle (event by event then)."""
        if self._graph is not None:
            return self._graph or None
        if any(subs is None for subs in self._subs_of.values()):
            return None
        graph = self._links()
        order: list[str] = []
        while len(order) < len(graph):
            ready = [
                p
                for p in self.participants
                if p not in order
                and all(u in order or d > 0 for u, d in graph[p].items() if u != self.node.name)
            ]
            if not ready:
                self._graph = {}  # a zero-delay cycle
                return None
            order += ready
        self._order = tuple(order)
        self._upstream = {p: tuple(u for u in graph[p] if u != self.node.name) for p in graph}
        self._rig_upstream = self._upstream_of_rig()
        for p in self.participants:  # the event-by-event rounds so far have finished here
            self._done_s[p] = self._granted_s[p] = self.node.clock.now_s()
        self._graph = graph
        return graph

    def _instant_upstream(self) -> dict[str, frozenset[str]] | None:
        """Per participant, those that must finish an instant before it starts it: its
        upstream over zero-delay links, transitively, except those on a zero-delay cycle
        with it (they share the instant's rounds). None until every participant has acked."""
        if self._before is None and all(subs is not None for subs in self._subs_of.values()):
            links = self._links()
            reach: dict[str, set[str]] = {p: set() for p in self.participants}
            for p, found in reach.items():
                todo = [p]
                while todo:
                    for u, d in links[todo.pop()].items():
                        if d == 0 and u != self.node.name and u not in found:
                            found.add(u)
                            todo.append(u)
            self._before = {
                p: frozenset(u for u in found if p not in reach[u]) for p, found in reach.items()
            }
        return self._before

    def _check_alive(self, t_s: float) -> None:
        """A participant whose liveliness went fails the run even while it has nothing to do:
        as stalled if its process is still there, else as dead. Called holding `_cv`."""
        gone = sorted(self._died & set(self.participants))
        if not gone:
            return
        states = {name: self._state_after_grace(name) for name in gone}
        stalled = [n for n, state in states.items() if state in _THERE]
        if stalled:
            raise NodeStalledError(
                "; ".join(
                    f"{self._unanswered(n)} (process {states[n]}; its bus session was dropped: "
                    "a process that answers no keep-alive loses it after the lease)"
                    for n in stalled
                )
            )
        exited = all(state is ProcessState.EXITED for state in states.values())
        how = "process exited" if exited else "liveliness gone"
        raise NodeDiedError(f"participant(s) {gone} died ({how}) at grant t={t_s}")

    def _state_after_grace(self, name: str) -> ProcessState:
        """The OS state of `name`'s process; one that still runs gets `EXIT_GRACE_S` to exit
        (its node closes before it exits). Waits on `_cv`, so callbacks go on meanwhile."""
        deadline = time.monotonic() + EXIT_GRACE_S
        state = self.process_state(name)
        while state is ProcessState.RUNNING and time.monotonic() < deadline:
            self._cv.wait(0.05)
            state = self.process_state(name)
        return state

    def _unanswered(self, name: str) -> str:
        """'stalled: <name> has not answered grant #N (t=T) for X s', N its oldest grant
        without an ack (or that it has none outstanding)."""
        now = time.monotonic()
        pending = self._outstanding[name]
        if pending:
            seq = min(pending)
            t_s, _payload, sent_at = pending[seq]
        elif self._round_open is not None and name not in self._acks:
            grant, sent_at = self._round_open
            if not grant.addressed_to(name):
                return f"stalled: {name}, with no grant outstanding"
            seq, t_s = grant.seq, grant.t_s
        else:
            return f"stalled: {name}, with no grant outstanding"
        return f"stalled: {name} has not answered grant #{seq} (t={t_s}) for {now - sent_at:.1f} s"

    def _timeout_error(self, late: list[str]) -> LockstepError:
        """The error of participants that did not ack within `ack_timeout_s`: each named by
        the OS's state of its process, its liveliness and heartbeat (a dead one makes it a
        NodeDiedError)."""
        states = {name: self.process_state(name) for name in late}
        parts = []
        for name in late:
            status = self._status.get(name)
            alive = "alive" if name in self._alive else "no liveliness token"
            state = status.state if status else "no status seen"
            waiting = status.waiting_for if status else None
            head = (
                f"died: {name} (process exited)"
                if states[name] is ProcessState.EXITED
                else self._unanswered(name)
            )
            parts.append(
                f"{head} (process {states[name]}; {alive}, state {state}, waiting for {waiting})"
            )
        message = f"no ack within {self.ack_timeout_s} s: {'; '.join(parts)}"
        if late and all(s is ProcessState.EXITED for s in states.values()):
            return NodeDiedError(message)
        return AckTimeoutError(message)

    # ---- event-by-event rounds ------------------------------------------------------------

    def _round(self, grant_t: float, own_sent: dict[str, int]) -> float:
        """One grant at grant_t to those that need it; the coordinator's own node runs its
        events up to grant_t too. Returns the next event time of the run."""
        with self._cv:
            self._check_alive(grant_t)
            self._seq += 1
        counts = self._counts(own_sent)
        due = [p for p in self.participants if self._needs_round(p, grant_t, counts)]
        before = self._instant_upstream()
        # a participant waits while one that can still send it something due at grant_t
        # has work at grant_t: it then handles those messages before its own timers of the
        # instant, as in the pipeline
        to = tuple(p for p in due if before is None or before[p].isdisjoint(due))
        grant = Grant(self._seq, grant_t, counts, to)
        payload = grant.to_json()
        if to:
            self.node._put_control(keys.CLOCK_GRANT, payload, declared=True)
            self.rounds += 1
        while not self.node.process_grant(grant):
            self.node.pump(0.01)
        self._round_open = (grant, time.monotonic())
        try:
            acks = self._wait_acks(grant, payload) if to else []
        finally:
            self._round_open = None
        next_s = math.inf
        for ack in acks:
            self._sent[ack.name] = ack.sent
            self._next_of[ack.name] = ack.next_event_s
            self._quiet_until[ack.name] = ack.next_send_s if ack.quiet else -math.inf
            self._seen[ack.name] = counts
            if self._subs_of[ack.name] is None:
                self._subs_of[ack.name] = tuple(
                    zenoh.KeyExpr(keys.full_key(self.node.prefix, sub)) for sub in ack.subscriptions
                )
                self._pubs_of[ack.name] = ack.publishes
            next_s = min(next_s, ack.sent_min_deliver_at_s)
        return min([next_s, *self._next_of.values()])  # no participants: only our own

    def _needs_round(self, name: str, t_s: float, counts: Counts) -> bool:
        """Whether `name` has an event due by t_s or may receive a message it has not seen.

        A participant left out keeps its clock and queue; since counts are cumulative, the
        next grant it takes part in releases everything it missed, in order."""
        if self._next_of[name] <= t_s or self._subs_of[name] is None:
            return True
        seen = self._seen[name]
        for publisher, per_key in counts.items():
            before = seen.get(publisher, {})
            for key, n in per_key.items():
                if n > before.get(key, 0) and self._subscribed(name, key):
                    return True
        return False

    def _subscribed(self, name: str, key: str) -> bool:
        hit = self._match.get((name, key))
        if hit is None:
            full = zenoh.KeyExpr(keys.full_key(self.node.prefix, key))
            hit = any(full.intersects(sub) for sub in self._subs_of[name] or ())
            self._match[(name, key)] = hit
        return hit

    def _wait_acks(self, grant: Grant, payload: bytes) -> list[Ack]:
        start = time.monotonic()
        resend_at = start + self.resend_period_s
        wanted = grant.to if grant.to is not None else self.participants
        with self._cv:
            while True:
                self._check_alive(grant.t_s)
                for ack in self._inbox:
                    if ack.seq == grant.seq:
                        self._acks[ack.name] = ack
                self._inbox.clear()
                missing = [p for p in wanted if p not in self._acks]
                if not missing:
                    acks = [self._acks[p] for p in wanted]
                    self._acks.clear()
                    return acks
                now = time.monotonic()
                if now - start > self.ack_timeout_s:
                    raise self._timeout_error(missing)
                if now >= resend_at:
                    self.node._put_control(keys.CLOCK_GRANT, payload, declared=True)
                    resend_at = now + self.resend_period_s
                self._cv.wait(min(resend_at - now, 0.1))

    def close(self) -> None:
        """Undeclare the coordinator's subscriptions (the node is closed by its owner)."""
        for sub in self._subs:
            sub.undeclare()
