"""The lockstep protocol: grant and ack messages, and the event queue of one node.

A grant says "advance to t_s" and carries, for every participant, how many messages it has put
on every key so far. A node releases exactly that many messages of each (publisher, key) it
subscribes to, waiting for those still in flight (the barrier accounts for messages, not only
for acks), runs every released message and timer due at or before t_s in time order, and acks
with its own sent counts, the time of its next pending event, the earliest delivery time of
what it sent, and (for the pipeline) what it subscribes to and publishes on with the least
link delays, its next sending timer and whether its handlers are quiet. The coordinator
(`rlrws.bus.coordinator`) never grants a node a time for which a message could still arrive
for it: latency is exact even for a hop that relays within the same instant.

`EventQueue` is pure (no I/O, no threads) so the ordering rules are unit-tested directly.
"""

from __future__ import annotations

import heapq
import math
from collections import deque
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Annotated

import msgspec

from rlrws.bus.clock import Timer
from rlrws.bus.envelope import Envelope
from rlrws.messages.base import MAX_FLOAT

Counts = dict[str, dict[str, int]]


class LockstepError(RuntimeError):
    """The lockstep run cannot go on (a node did not ack, died, or sent a bad message)."""


Time = Annotated[float, msgspec.Meta(ge=-MAX_FLOAT, le=MAX_FLOAT)]
"""A finite time on the wire (a grant's)."""
OptTime = Time | None
"""A time on the wire where null means none (an ack's: infinity in memory)."""
Delay = Annotated[float, msgspec.Meta(ge=0, le=MAX_FLOAT)]


class Grant(msgspec.Struct, frozen=True, omit_defaults=True):
    """ "Advance to t_s": `seq` numbers grants; `counts[publisher][key]` = messages sent so far.

    A msgspec struct, parsed from its JSON with its types checked in one call (a grant goes
    to a participant about five times a simulated second)."""

    seq: int
    t_s: Time
    counts: Counts
    to: tuple[str, ...] | None = None
    """The participants this round is for (None: all). The others have nothing due by t_s and
    nothing new to receive, so they sit the round out: no processing, no ack."""
    hold_until_s: Time | None = None
    """A held clock (the rig's `warner-stall`): the node's clock first jumps to this time; what
    fell due before it runs then, each timer once (a stalled process's backlog)."""

    def addressed_to(self, name: str) -> bool:
        return self.to is None or name in self.to

    def to_json(self) -> bytes:
        """Compact JSON; `to` and `hold_until_s` only where set."""
        return _ENCODER.encode(self)

    @classmethod
    def from_json(cls, data: bytes) -> Grant:
        try:
            return _GRANT_DECODER.decode(data)
        except msgspec.DecodeError as err:
            raise ValueError(f"malformed grant: {err}") from None


class _AckWire(msgspec.Struct, frozen=True):
    """An ack as JSON carries it: times that are infinite (none pending) as null."""

    name: str
    seq: int
    sent: dict[str, int]
    next_event_s: OptTime
    sent_min_deliver_at_s: OptTime
    subscriptions: tuple[str, ...] = ()
    publishes: dict[str, Delay] = {}
    next_send_s: OptTime = None
    quiet: bool = False


def _inf_if_none(value: float | None) -> float:
    return math.inf if value is None else value


@dataclass(frozen=True, slots=True)
class Ack:
    """ "Done with grant `seq`": cumulative sent counts per key and the node's next times."""

    name: str
    seq: int
    sent: dict[str, int]
    next_event_s: float = math.inf
    sent_min_deliver_at_s: float = math.inf
    subscriptions: tuple[str, ...] = ()
    """Key suffixes (expressions) the node's data subscriptions match: who needs a round."""
    publishes: dict[str, float] = field(default_factory=dict)
    """Key suffix of each publisher -> the least delay of its link: whom the node may send
    to, and how far ahead of the node's own time that can arrive."""
    next_send_s: float = math.inf
    """The next time a timer that may publish is due."""
    quiet: bool = False
    """True if no message handler of the node publishes: then it sends nothing before
    `next_send_s`, whatever it receives."""

    def to_json(self) -> bytes:
        """Compact JSON, an infinite time as null (msgspec's encoder writes it so)."""
        return _ENCODER.encode(
            _AckWire(
                self.name,
                self.seq,
                self.sent,
                self.next_event_s,
                self.sent_min_deliver_at_s,
                self.subscriptions,
                self.publishes,
                self.next_send_s,
                self.quiet,
            )
        )

    @classmethod
    def from_json(cls, data: bytes) -> Ack:
        try:
            wire = _ACK_DECODER.decode(data)
        except msgspec.DecodeError as err:
            raise ValueError(f"malformed ack: {err}") from None
        return cls(
            wire.name,
            wire.seq,
            wire.sent,
            _inf_if_none(wire.next_event_s),
            _inf_if_none(wire.sent_min_deliver_at_s),
            wire.subscriptions,
            wire.publishes,
            _inf_if_none(wire.next_send_s),
            wire.quiet,
        )


_ENCODER = msgspec.json.Encoder()
_GRANT_DECODER = msgspec.json.Decoder(Grant)
_ACK_DECODER = msgspec.json.Decoder(_AckWire)


@dataclass(slots=True)
class _Due:
    """A released message: its delivery time, the stream it came on, what it carries."""

    t_s: float
    stream: int
    envelope: Envelope
    payload: bytes


_Queued = tuple[float, str, str, int, int, _Due]
"""A released message in the queue's heap under its lockstep tie rule's key: (time,
publisher, key, seq, arrival). The arrival count is unique, so entries compare in C and never
reach the message itself (a dataclass's `__lt__` is a Python call per comparison, about
20,000 a warner's run)."""


@dataclass(slots=True)
class Missing:
    """A (stream, publisher, key) whose counted messages have not all arrived yet."""

    stream: int
    publisher: str
    key: str
    have: int
    need: int


class EventQueue:
    """The messages and timers of one lockstep node.

    Messages arrive per *stream* (one per subscription, so overlapping subscriptions each see
    every message once). A message is only eligible once a grant counts it, so whether it
    arrived before or after the node finished the previous grant cannot change the outcome.
    Messages from a publisher the grant does not know are foreign: they are dropped.
    """

    def __init__(self) -> None:
        self._held: dict[tuple[int, str, str], deque[tuple[Envelope, bytes]]] = {}
        self._released: dict[tuple[int, str, str], int] = {}
        self._due: list[_Queued] = []
        self._timers: list[Timer] = []
        self._arrivals = 0
        self.foreign_dropped = 0

    def add_timer(self, timer: Timer) -> None:
        self._timers.append(timer)

    def add(self, stream: int, envelope: Envelope, payload: bytes) -> None:
        """Hold a message that arrived on `stream` until a grant counts it."""
        self._held.setdefault((stream, envelope.publisher, envelope.key), deque()).append(
            (envelope, payload)
        )

    def release(
        self, counts: Mapping[str, Mapping[str, int]], streams: Sequence[Callable[[str], bool]]
    ) -> list[Missing]:
        """Make the first counts[pub][key] messages of every (stream, key) eligible.

        `streams[i]` tells whether stream i subscribes to a key. Returns what is still in
        flight; call again when more messages have arrived.
        """
        for ident in list(self._held):
            if ident[1] not in counts:
                self.foreign_dropped += len(self._held.pop(ident))
        missing = []
        for publisher, per_key in counts.items():
            for key, need in per_key.items():
                for stream, wants in enumerate(streams):
                    if wants(key):
                        missing += self._release_one((stream, publisher, key), need)
        return missing

    def _release_one(self, ident: tuple[int, str, str], need: int) -> list[Missing]:
        done = self._released.get(ident, 0)
        held = self._held.get(ident)
        while done < need and held:
            envelope, payload = held.popleft()
            self._arrivals += 1
            t_s = envelope.deliver_at_s
            due = _Due(t_s, ident[0], envelope, payload)
            heapq.heappush(
                self._due,
                (t_s, envelope.publisher, envelope.key, envelope.seq, self._arrivals, due),
            )
            done += 1
        self._released[ident] = done
        if done < need:
            return [Missing(ident[0], ident[1], ident[2], done, need)]
        return []

    def next_event_s(self) -> float:
        """The earliest time of anything pending here (released or not, message or timer)."""
        times = [self._due[0][0]] if self._due else []
        times += [held[0][0].deliver_at_s for held in self._held.values() if held]
        times += [timer.due_s for timer in self._timers]
        return min(times, default=math.inf)

    def pop_due(self, t_s: float) -> Iterator[_Due | Timer]:
        """Yield released messages and timers due at or before t_s, in time order.

        At equal times messages come first (by publisher, key, seq), then timers in the order
        they were added. A timer is yielded before it is moved on; the consumer calls
        `Timer.fired` after running it, so the queue re-reads its next time.
        """
        due, timers = self._due, self._timers
        while True:
            msg_t = due[0][0] if due else math.inf
            timer, timer_t = None, math.inf
            for candidate in timers:  # the first of the earliest: the order they were added
                if candidate.due_s < timer_t:
                    timer, timer_t = candidate, candidate.due_s
            if msg_t <= timer_t and msg_t <= t_s:
                yield heapq.heappop(due)[-1]
            elif timer is not None and timer_t <= t_s:
                yield timer
            else:
                return
