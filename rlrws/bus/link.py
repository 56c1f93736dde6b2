"""Link emulation, applied by the emitter: latency, jitter, loss, duplication, reorder, corruption.

The emulator is pure and seeded: given its settings, its stream name and the sequence of calls
it returns the same deliveries on every run, so a lockstep run with loss is reproducible. Each
link (publisher, key) gets its own random stream derived from the seed and the stream name, so
two links with the same settings do not lose the same messages.
"""

from __future__ import annotations

import hashlib
import random
from typing import Literal

from pydantic import ConfigDict, Field, field_validator, model_validator

from rlrws.bus.link_faults import build_link_faults, flip_bits
from rlrws.common.settings_file import StrictNumbers
from rlrws.messages.faults import KINDS, LINKS, FaultSpec

DEFAULT_LATENCY_S = 0.150
"""The latency of an emulated V2X or GNSS link unless a scenario or a config says otherwise
(the paper's 150 ms): `LinkSettings`' default, rsu-sim's air, a scenario's link, MIL's latency
model and the bus benchmark all read it from here."""


class GilbertElliott(StrictNumbers):
    """Two-state burst loss: transitions are drawn once per message, before the loss."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    p_good_to_bad: float = Field(..., ge=0, le=1)
    p_bad_to_good: float = Field(..., ge=0, le=1)
    loss_in_bad: float = Field(1.0, ge=0, le=1)


class LinkSettings(StrictNumbers):
    """One emulated link. `jitter_s` is the normal's standard deviation, the uniform's
    half-width or the exponential's mean extra delay; delays never go below zero."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    latency_s: float = Field(DEFAULT_LATENCY_S, ge=0, allow_inf_nan=False)
    distribution: Literal["constant", "normal", "uniform", "exponential"] = "constant"
    jitter_s: float = Field(0.0, ge=0, allow_inf_nan=False)
    loss_p: float = Field(0.0, ge=0, le=1, description="independent loss probability")
    burst: GilbertElliott | None = None
    duplicate_p: float = Field(0.0, ge=0, le=1, description="chance of a second copy")
    reorder_p: float = Field(0.0, ge=0, le=1, description="chance of an extra delay")
    reorder_delay_s: float = Field(0.0, ge=0, allow_inf_nan=False)
    corrupt_p: float = Field(0.0, ge=0, le=1, description="chance of one flipped bit per copy")
    seed: int = 0
    faults: tuple[FaultSpec, ...] = Field(
        (),
        description="windowed link faults (rlrws.bus.link_faults), each on its own stream; "
        "a scenario declares them in [[faults]]",
    )

    @field_validator("faults")
    @classmethod
    def _link_kinds(cls, faults: tuple[FaultSpec, ...]) -> tuple[FaultSpec, ...]:
        return KINDS.validate(faults, at=LINKS)

    @model_validator(mode="after")
    def _check(self) -> LinkSettings:
        if self.distribution == "constant" and self.jitter_s > 0:
            raise ValueError("jitter_s > 0 needs distribution normal, uniform or exponential")
        if self.reorder_p > 0 and self.reorder_delay_s == 0:
            raise ValueError("reorder_p > 0 needs reorder_delay_s > 0 to reorder anything")
        return self

    @property
    def min_delay_s(self) -> float:
        """The least delay any delivery can have: what lockstep may look ahead by."""
        match self.distribution:
            case "normal":
                return 0.0  # unbounded below, clipped at zero
            case "uniform":
                return max(0.0, self.latency_s - self.jitter_s)
            case _:
                return self.latency_s


class LinkEmulator:
    """Turns one emitted message into zero or more (payload, deliver_at_s) deliveries."""

    def __init__(self, settings: LinkSettings, stream: str = "") -> None:
        self.settings = settings
        digest = hashlib.sha256(f"{settings.seed}:{stream}".encode()).digest()
        self._rng = random.Random(int.from_bytes(digest[:8], "little"))
        self._bad = False
        self.counters = {"offered": 0, "lost": 0, "duplicated": 0, "reordered": 0, "corrupted": 0}
        self.faults = build_link_faults(settings.faults)
        # A constant delay and no chance of loss, duplicate, reorder or corruption: every
        # draw of `_link` would be compared with zero, so none is made (the deliveries are the
        # same; nothing else reads this link's generator).
        self._plain = (
            settings.distribution == "constant"
            and settings.burst is None
            and not any(
                (settings.loss_p, settings.duplicate_p, settings.reorder_p, settings.corrupt_p)
            )
        )

    def apply(self, payload: bytes, created_s: float) -> list[tuple[bytes, float]]:
        """The deliveries of a message created at `created_s`, in emission order: the link's
        own, then each windowed fault's change to them."""
        deliveries = self._link(payload, created_s)
        for fault in self.faults:
            deliveries = fault.apply(deliveries, created_s)
        return deliveries

    def _link(self, payload: bytes, created_s: float) -> list[tuple[bytes, float]]:
        s, rng = self.settings, self._rng
        self.counters["offered"] += 1
        if self._plain:
            return [(payload, created_s + s.latency_s)]
        if self._lost():
            self.counters["lost"] += 1
            return []
        copies = 2 if rng.random() < s.duplicate_p else 1
        self.counters["duplicated"] += copies - 1
        deliveries = []
        for _ in range(copies):
            delay_s = self._delay_s()
            if rng.random() < s.reorder_p:
                delay_s += s.reorder_delay_s
                self.counters["reordered"] += 1
            data = payload
            if payload and rng.random() < s.corrupt_p:
                data = flip_bits(payload, rng)
                self.counters["corrupted"] += 1
            deliveries.append((data, created_s + delay_s))
        return deliveries

    def _lost(self) -> bool:
        s, rng = self.settings, self._rng
        lost = rng.random() < s.loss_p
        if s.burst is not None:
            flip_p = s.burst.p_bad_to_good if self._bad else s.burst.p_good_to_bad
            if rng.random() < flip_p:
                self._bad = not self._bad
            lost = (rng.random() < s.burst.loss_in_bad and self._bad) or lost
        return lost

    def _delay_s(self) -> float:
        s, rng = self.settings, self._rng
        match s.distribution:
            case "constant":
                return s.latency_s
            case "normal":
                return max(0.0, rng.gauss(s.latency_s, s.jitter_s))
            case "uniform":
                return max(0.0, s.latency_s + rng.uniform(-s.jitter_s, s.jitter_s))
            case "exponential":
                return s.latency_s + (rng.expovariate(1 / s.jitter_s) if s.jitter_s else 0.0)
