"""The rig's side of lockstep: grants simulated time and waits for every participant.

`advance_to(T)` runs rounds: each grants t = min(T, earliest pending event of the run) with the
sent counts of every participant, runs the rig's own due events (so the rig reads what was
delivered to it, e.g. warnings, at their exact times), and waits for all acks. An event can only
cause events at or after its own time, so granting the run's earliest event time never lets a
node pass a time at which a message could still arrive for it. Rounds at the same time repeat
(superdense time) while a hop relays with zero delay; it ends with a round at exactly T.
"""

from __future__ import annotations

import json
import math
import threading
import time
from collections.abc import Sequence

import zenoh

from rlrws.bus import keys
from rlrws.bus.lockstep import Ack, Counts, Grant, LockstepError
from rlrws.bus.node import Node

MAX_ROUNDS_PER_INSTANT = 10_000


class NodeDiedError(LockstepError):
    """A participant's liveliness token went away (the process exited or crashed)."""


class AckTimeoutError(LockstepError):
    """A participant did not ack a grant in time."""


class LockstepCoordinator:
    """Drives a lockstep run from the rig's node (which must be in lockstep mode)."""

    def __init__(
        self,
        node: Node,
        participants: Sequence[str],
        ack_timeout_s: float = 10.0,
        resend_period_s: float = 1.0,
    ) -> None:
        if not node.lockstep:
            raise ValueError("the coordinator's node must have time_mode='lockstep'")
        if node.name in participants:
            raise ValueError(f"the coordinator {node.name!r} cannot be its own participant")
        self.node = node
        self.participants = tuple(keys.check_name(p) for p in participants)
        self.ack_timeout_s = ack_timeout_s
        self.resend_period_s = resend_period_s
        self.rounds = 0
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
        self._pubs_of: dict[str, tuple[str, ...]] = {p: () for p in self.participants}
        self._order: list[tuple[str, ...]] | None = None  # [] once a cycle was found
        self._status: dict[str, dict[str, object]] = {}
        session = node._session
        self._subs = [
            session.declare_subscriber(
                keys.full_key(node.prefix, keys.CLOCK_ACK_ALL), self._on_ack
            ),
            session.declare_subscriber(
                keys.full_key(node.prefix, keys.NODE_STATUS_ALL), self._on_status
            ),
            session.liveliness().declare_subscriber(
                keys.full_key(node.prefix, keys.NODE_ALIVE_ALL), self._on_alive, history=True
            ),
        ]
        node._coordinated = True
        node.start()

    # ---- callbacks (Zenoh threads) --------------------------------------------------------

    def _on_ack(self, sample: zenoh.Sample) -> None:
        try:
            ack = Ack.from_json(sample.payload.to_bytes())
        except ValueError:
            self.node.counters["malformed"] += 1
            return
        with self._cv:
            if ack.name in self._sent and ack.seq == self._seq:
                self._acks[ack.name] = ack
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

    def _on_status(self, sample: zenoh.Sample) -> None:
        try:
            body = json.loads(sample.payload.to_bytes())
            self._status[str(body["name"])] = body
        except (ValueError, KeyError, TypeError):
            self.node.counters["malformed"] += 1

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

    def advance_to(self, t_s: float) -> None:
        """Run the whole system up to simulated time `t_s` (inclusive), exactly."""
        clock = self.node.clock
        if t_s < clock.now_s():
            raise ValueError(f"cannot advance to {t_s}: the run is already at {clock.now_s()}")
        levels = self._levels()
        if levels is not None:
            self._sweep(t_s, levels)
            return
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

    def _sweep(self, t_s: float, levels: list[tuple[str, ...]]) -> None:
        """One round per level, all at t_s: upstream participants finish t_s before those
        that hear them. A node that has run every event up to t_s with all its inputs up to
        t_s counted can only send messages due after t_s from then on, so its downstream
        gets, in its grant, everything due by t_s: as exact as granting every event time."""
        for level in levels:
            own_sent, own_earliest = self.node.take_sent()
            next_s = self._round(t_s, own_sent, among=level, local=False)
            self._next_s = min(next_s, own_earliest)
        own_sent, _ = self.node.take_sent()
        self._next_s = self._round(t_s, own_sent, among=())  # the rig hears every level

    def dependency_levels(self) -> list[tuple[str, ...]] | None:
        """The sweep order in use (None: event-by-event grants)."""
        return self._levels()

    def _levels(self) -> list[tuple[str, ...]] | None:
        """The participants in dependency order (who publishes what who subscribes to), or
        None while some have not acked yet or the dependencies have a cycle (then rounds go
        event by event, which is exact for any topology)."""
        if self._order is not None:
            return self._order or None
        if any(subs is None for subs in self._subs_of.values()):
            return None
        upstream = {
            p: {
                q
                for q in self.participants
                if q != p and any(self._subscribed(p, key) for key in self._pubs_of[q])
            }
            for p in self.participants
        }
        levels: list[tuple[str, ...]] = []
        done: set[str] = set()
        while len(done) < len(self.participants):
            ready = tuple(p for p in self.participants if p not in done and upstream[p] <= done)
            if not ready:
                self._order = []  # a cycle: event by event from now on
                return None
            levels.append(ready)
            done |= set(ready)
        self._order = levels
        return levels

    def _check_alive(self, t_s: float) -> None:
        """A participant that died fails the run even while it has nothing to do."""
        if self._died & set(self.participants):
            dead = sorted(self._died)
            raise NodeDiedError(f"participant(s) {dead} died (liveliness gone) at grant t={t_s}")

    def _round(
        self,
        grant_t: float,
        own_sent: dict[str, int],
        among: Sequence[str] | None = None,
        local: bool = True,
    ) -> float:
        """One grant at grant_t to those of `among` (default: all) that need it; `local`: the
        coordinator's own node runs its events up to grant_t too."""
        with self._cv:
            self._check_alive(grant_t)
            self._seq += 1
            self._acks.clear()
            counts: Counts = {name: dict(sent) for name, sent in self._sent.items()}
        counts[self.node.name] = own_sent
        candidates = self.participants if among is None else among
        to = tuple(p for p in candidates if self._needs_round(p, grant_t, counts))
        grant = Grant(self._seq, grant_t, counts, to)
        payload = grant.to_json()
        if to:
            self.node._put_control(keys.CLOCK_GRANT, payload)
        self.rounds += 1
        while local and not self.node.process_grant(grant):
            self.node.pump(0.01)
        acks = self._wait_acks(grant, payload) if to else []
        next_s = math.inf
        with self._cv:
            for ack in acks:
                self._sent[ack.name] = ack.sent
                self._next_of[ack.name] = ack.next_event_s
                self._seen[ack.name] = counts
                if self._subs_of[ack.name] is None:
                    self._subs_of[ack.name] = tuple(
                        zenoh.KeyExpr(keys.full_key(self.node.prefix, sub))
                        for sub in ack.subscriptions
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
        with self._cv:
            while True:
                self._check_alive(grant.t_s)
                wanted = grant.to if grant.to is not None else self.participants
                missing = [p for p in wanted if p not in self._acks]
                if not missing:
                    return [self._acks[p] for p in wanted]
                now = time.monotonic()
                if now - start > self.ack_timeout_s:
                    raise AckTimeoutError(self._describe_timeout(grant, missing))
                if now >= resend_at:
                    self.node._put_control(keys.CLOCK_GRANT, payload)
                    resend_at = now + self.resend_period_s
                self._cv.wait(min(resend_at - now, 0.1))

    def _describe_timeout(self, grant: Grant, missing: list[str]) -> str:
        parts = []
        for name in missing:
            status = self._status.get(name)
            alive = "alive" if name in self._alive else "no liveliness token"
            waiting = status.get("waiting_for") if status else None
            state = status.get("state") if status else "no status seen"
            parts.append(f"{name} ({alive}, state {state}, waiting for {waiting})")
        return (
            f"no ack within {self.ack_timeout_s} s for grant #{grant.seq} t={grant.t_s}"
            f" from: {'; '.join(parts)}"
        )

    def close(self) -> None:
        """Undeclare the coordinator's subscriptions (the node is closed by its owner)."""
        for sub in self._subs:
            sub.undeclare()
