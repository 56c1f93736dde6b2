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
import json
import math
from collections import deque
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from rlrws.bus.clock import Timer
from rlrws.bus.envelope import Envelope

Counts = dict[str, dict[str, int]]


class LockstepError(RuntimeError):
    """The lockstep run cannot go on (a node did not ack, died, or sent a bad message)."""


def _opt_time(value: float) -> float | None:
    return None if math.isinf(value) else value


def _time(value: Any, what: str) -> float:
    if value is None:
        return math.inf
    if not isinstance(value, int | float) or isinstance(value, bool) or math.isnan(value):
        raise ValueError(f"{what} must be a number or null, got {value!r}")
    return float(value)


def _delay(value: Any, what: str) -> float:
    delay = _time(value, what)
    if not 0 <= delay < math.inf:
        raise ValueError(f"{what} must be a delay >= 0, got {value!r}")
    return delay


@dataclass(frozen=True, slots=True)
class Grant:
    """ "Advance to t_s": `seq` numbers grants; `counts[publisher][key]` = messages sent so far."""

    seq: int
    t_s: float
    counts: Counts
    to: tuple[str, ...] | None = None
    """The participants this round is for (None: all). The others have nothing due by t_s and
    nothing new to receive, so they sit the round out: no processing, no ack."""
    hold_until_s: float | None = None
    """A held clock (the rig's `warner-stall`): the node's clock first jumps to this time; what
    fell due before it runs then, each timer once (a stalled process's backlog)."""

    def addressed_to(self, name: str) -> bool:
        return self.to is None or name in self.to

    def to_json(self) -> bytes:
        to = None if self.to is None else list(self.to)
        body: dict[str, Any] = {"seq": self.seq, "t_s": self.t_s, "counts": self.counts, "to": to}
        if self.hold_until_s is not None:
            body["hold_until_s"] = self.hold_until_s
        return json.dumps(body).encode()

    @classmethod
    def from_json(cls, data: bytes) -> Grant:
        try:
            raw = json.loads(data)
            counts = {
                str(pub): {str(k): int(n) for k, n in per_key.items()}
                for pub, per_key in raw["counts"].items()
            }
            to = raw.get("to")
            names = None if to is None else tuple(str(n) for n in to)
            hold = raw.get("hold_until_s")
            hold_s = None if hold is None else _time(hold, "hold_until_s")
            return cls(int(raw["seq"]), _time(raw["t_s"], "t_s"), counts, names, hold_s)
        except (ValueError, KeyError, TypeError, AttributeError) as err:
            raise ValueError(f"malformed grant: {err!r}") from None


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
        return json.dumps(
            {
                "name": self.name,
                "seq": self.seq,
                "sent": self.sent,
                "next_event_s": _opt_time(self.next_event_s),
                "sent_min_deliver_at_s": _opt_time(self.sent_min_deliver_at_s),
                "subscriptions": list(self.subscriptions),
                "publishes": self.publishes,
                "next_send_s": _opt_time(self.next_send_s),
                "quiet": self.quiet,
            }
        ).encode()

    @classmethod
    def from_json(cls, data: bytes) -> Ack:
        try:
            raw = json.loads(data)
            return cls(
                str(raw["name"]),
                int(raw["seq"]),
                {str(k): int(n) for k, n in raw["sent"].items()},
                _time(raw["next_event_s"], "next_event_s"),
                _time(raw["sent_min_deliver_at_s"], "sent_min_deliver_at_s"),
                tuple(str(k) for k in raw.get("subscriptions", ())),
                {
                    str(k): _delay(d, f"publishes[{k!r}]")
                    for k, d in raw.get("publishes", {}).items()
                },
                _time(raw.get("next_send_s"), "next_send_s"),
                bool(raw.get("quiet", False)),
            )
        except (ValueError, KeyError, TypeError, AttributeError) as err:
            raise ValueError(f"malformed ack: {err!r}") from None


@dataclass(order=True, slots=True)
class _Due:
    """A released message; the order is the lockstep tie rule (time, publisher, key, seq)."""

    t_s: float
    publisher: str
    key: str
    seq: int
    arrival: int
    stream: int = field(compare=False)
    envelope: Envelope = field(compare=False)
    payload: bytes = field(compare=False)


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
        self._due: list[_Due] = []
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
            heapq.heappush(
                self._due,
                _Due(
                    envelope.deliver_at_s,
                    envelope.publisher,
                    envelope.key,
                    envelope.seq,
                    self._arrivals,
                    ident[0],
                    envelope,
                    payload,
                ),
            )
            done += 1
        self._released[ident] = done
        if done < need:
            return [Missing(ident[0], ident[1], ident[2], done, need)]
        return []

    def next_event_s(self) -> float:
        """The earliest time of anything pending here (released or not, message or timer)."""
        times = [self._due[0].t_s] if self._due else []
        times += [held[0][0].deliver_at_s for held in self._held.values() if held]
        times += [timer.due_s for timer in self._timers]
        return min(times, default=math.inf)

    def pop_due(self, t_s: float) -> Iterator[_Due | Timer]:
        """Yield released messages and timers due at or before t_s, in time order.

        At equal times messages come first (by publisher, key, seq), then timers in the order
        they were added. A timer is yielded before it is moved on; the consumer calls
        `Timer.fired` after running it, so the queue re-reads its next time.
        """
        while True:
            msg_t = self._due[0].t_s if self._due else math.inf
            timer = min(self._timers, key=lambda tm: tm.due_s, default=None)
            timer_t = timer.due_s if timer is not None else math.inf
            if msg_t <= timer_t and msg_t <= t_s:
                yield heapq.heappop(self._due)
            elif timer is not None and timer_t <= t_s:
                yield timer
            else:
                return
