"""The common base of injected faults: a fault's window, its seeded stream, its parameters
and the registry of kinds.

A fault is declared in a scenario's `[[faults]]` table and applied where it lives: in
`rsu-sim` (`rsu_sim.faults`), on an emulated link (`rlrws.bus.link_faults`), in `obu-sim`
(`obu_sim.faults`) or in the rig (`hil.faults`). The rig validates every table against the
union of those registries and hands each process the `FaultSpec`s it applies in its settings;
the process validates them again against its own kinds. The warner never applies a fault:
its inputs only carry their consequences.

This module sits below every process (it imports only pydantic and the standard library), so
both simulators and the bus can build on it without importing each other.
"""

from __future__ import annotations

import difflib
import hashlib
import random
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from typing import Any, Generic, Literal, TypeVar

from pydantic import BaseModel, ConfigDict, Field, ValidationError

FaultLocation = Literal["rsu", "link", "obu", "rig"]
"""Where a kind is applied: the roadside unit, an emulated link, the on-board unit (and the
vehicle network it simulates), or the rig itself (processes, clocks)."""
TargetKind = Literal["none", "signal_group", "link", "vehicle", "lane"]
"""What a kind's `target` names (`none`: a kind that takes no target)."""


class FaultParams(BaseModel):
    """Base of every kind's own parameters: frozen, no unknown key, finite numbers only."""

    model_config = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False)


class NoParams(FaultParams):
    """A kind with nothing to set."""


class FaultSpec(BaseModel):
    """One fault as a process gets it: the kind, its window on the run's clock (scenario
    seconds), its target, its parameters (validated by the kind's model) and the seed of its
    own random stream (derived by the rig from the scenario seed, the fault's index and kind:
    `stream_seed`)."""

    model_config = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False)

    kind: str = Field(min_length=1)
    start_s: float = Field(0.0, ge=0)
    duration_s: float | None = Field(None, gt=0, description="None: until the run ends")
    target: int | str | None = None
    params: dict[str, Any] = Field(default_factory=dict)
    seed: int = Field(0, ge=0)

    @property
    def end_s(self) -> float:
        return self.start_s + self.duration_s if self.duration_s is not None else float("inf")

    def active(self, t_s: float) -> bool:
        """Whether the fault acts at `t_s`: start_s <= t_s < start_s + duration_s."""
        return self.start_s <= t_s < self.end_s

    def rng(self) -> random.Random:
        """A new random stream of this fault (the same on every run with the same seed)."""
        return random.Random(self.seed)


def stream_seed(scenario_seed: int, index: int, kind: str) -> int:
    """The seed of fault number `index` (of kind `kind`) in a scenario seeded `scenario_seed`:
    its own stream, so adding a fault never changes what another one draws."""
    digest = hashlib.sha256(f"{scenario_seed}:{index}:{kind}".encode()).digest()
    return int.from_bytes(digest[:8], "little") >> 1


P = TypeVar("P", bound=FaultParams)


@dataclass(frozen=True, slots=True)
class FaultKind(Generic[P]):
    """One kind of fault: its name, where it lives, what its target names, its parameters'
    model, and `build(spec, params, context)`, the apply function (usually the fault's
    class), which returns the object the process calls. Its interface is the location's:
    `rsu_sim.faults.RsuFault`, `rlrws.bus.link_faults.LinkFault`, `obu_sim.faults.ObuFault`,
    `hil.faults.rig`."""

    name: str
    lives: FaultLocation
    params: type[P]
    build: Callable[..., Any]
    summary: str
    target: TargetKind = "none"
    target_required: bool = False


class FaultError(ValueError):
    """A fault table that does not validate; the message is one line naming what is wrong."""


class FaultKinds:
    """A registry of kinds by name (one per location, and the union of them all)."""

    def __init__(self, kinds: Iterable[FaultKind[Any]] = ()) -> None:
        self._kinds: dict[str, FaultKind[Any]] = {}
        for kind in kinds:
            self.add(kind)

    def add(self, kind: FaultKind[Any]) -> None:
        if kind.name in self._kinds:
            raise ValueError(f"fault kind {kind.name!r} registered twice")
        self._kinds[kind.name] = kind

    def __or__(self, other: FaultKinds) -> FaultKinds:
        return FaultKinds([*self._kinds.values(), *other._kinds.values()])

    def __contains__(self, name: object) -> bool:
        return name in self._kinds

    def __getitem__(self, name: str) -> FaultKind[Any]:
        return self._kinds[name]

    def names(self) -> list[str]:
        return sorted(self._kinds)

    def kinds(self) -> list[FaultKind[Any]]:
        return [self._kinds[n] for n in self.names()]

    def check(self, spec: FaultSpec) -> FaultParams:
        """The spec's validated parameters, or FaultError in one line naming the kind, the
        unknown parameter or the bad value."""
        kind = self._kinds.get(spec.kind)
        if kind is None:
            near = difflib.get_close_matches(spec.kind, self.names(), n=1)
            hint = f"did you mean {near[0]!r}?" if near else f"kinds: {', '.join(self.names())}"
            raise FaultError(f"unknown fault kind {spec.kind!r} ({hint})")
        if kind.target == "none" and spec.target is not None:
            raise FaultError(f"fault {spec.kind!r} takes no target")
        if kind.target_required and spec.target is None:
            raise FaultError(f"fault {spec.kind!r} needs a target ({kind.target})")
        if kind.target == "signal_group" and spec.target is not None:
            if isinstance(spec.target, bool) or not isinstance(spec.target, int):
                raise FaultError(
                    f"fault {spec.kind!r}: target {spec.target!r} is not a signal group"
                )
            if not 0 <= spec.target <= 255:
                raise FaultError(f"fault {spec.kind!r}: signal group {spec.target} not in 0..255")
        try:
            return kind.params.model_validate(spec.params)
        except ValidationError as err:
            raise FaultError(f"fault {spec.kind!r}: {_one_line(err)}") from None

    def validate(self, specs: Iterable[FaultSpec]) -> tuple[FaultSpec, ...]:
        """`specs` unchanged if each validates (for a settings model's validator)."""
        specs = tuple(specs)
        for spec in specs:
            self.check(spec)
        return specs

    def build(self, spec: FaultSpec, context: Any = None) -> Any:
        """The apply object of one spec (validated here)."""
        return self._kinds[spec.kind].build(spec, self.check(spec), context)


def _one_line(err: ValidationError) -> str:
    parts = []
    for e in err.errors():
        where = ".".join(map(str, e["loc"]))
        if e["type"] == "extra_forbidden":
            parts.append(f"unknown parameter {where!r}")
        else:
            msg = e["msg"].removeprefix("Value error, ")
            parts.append(f"{where}: {msg}" if where else msg)
    return "; ".join(parts)


def specs_at(specs: Iterable[FaultSpec], kinds: FaultKinds) -> tuple[FaultSpec, ...]:
    """The specs whose kinds are in `kinds` (one location's share of a run's faults)."""
    return tuple(s for s in specs if s.kind in kinds)
