"""The common base of injected faults: a fault's window, its seeded stream, its parameters,
the places where faults are applied (`Location`) and the registry of kinds (`KINDS`).

A fault is declared in a scenario's `[[faults]]` table and applied at its location: in
`rsu-sim` on the SPaT and MAP (`rsu`), on an RSU's air link (`air`), on the OBU's GNSS fix to
the warner (`gnss`), in `obu-sim` (`obu`) or in the rig (`rig`). The rig validates every table
against the registry and hands each process the `FaultSpec`s it applies in its settings; the
process validates them again, at its own location. The warner never applies a fault: its
inputs only carry their consequences.

A kind is one class (a subclass of its location's interface: `rsu_sim.faults.RsuFault`,
`rlrws.bus.link_faults.LinkFault`, `obu_sim.faults.ObuFault`, `hil.faults.rig.RigFault`)
with its parameters nested as `Params`, its `locations`, its `target` and a `summary`, built
as `cls(spec, params, context)`. It is registered by one entry point of the group
`rlrws.faults` (its name is the kind's), as warners are in `rlrws.warners`:

    [project.entry-points."rlrws.faults"]
    spat-frozen = "rsu_sim.faults:Frozen"

The registry reads the entry points' metadata only (names and where they point) until a kind
is asked for, and then loads that one class. So importing this module, or the scenario schema
that validates through it (`hil.scenarios.model`), imports no simulator: the import graph has
no edge from the rig's lower rooms to `rsu_sim` or `obu_sim`, and validating a scenario loads
the modules of the kinds it names, no more (a kind's module is the one that applies it: it
imports the messages it changes, never its process, node or bus session). Params cannot live
apart from their kind without making a kind two classes; a lazy registry keeps it one.

This module sits below every process (it imports only pydantic and the standard library), so
both simulators and the bus can build on it without importing each other.
"""

from __future__ import annotations

import hashlib
import random
import sys
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from importlib.metadata import EntryPoint, entry_points
from typing import Any, ClassVar, Literal

from pydantic import ConfigDict, Field, ValidationError

from rlrws.common.input_errors import did_you_mean, validation_message
from rlrws.common.settings_file import StrictNumbers

GROUP = "rlrws.faults"
"""The entry-point group of fault kinds."""

TargetKind = Literal["none", "signal_group", "link"]
"""What a kind's `target` names (`none`: a kind that takes no target; `link`: one of the
kind's locations, optionally one instance of it, `air` or `air:rsu-east`)."""


@dataclass(frozen=True, slots=True)
class Location:
    """Where faults are applied. `program`: what applies them (a console script of a run's
    process, or the rig); its instances are the run's processes of that program, the first
    named as the program (`rsu-sim`; a scenario's `[[rsus]]` are more instances of it).
    `settings_key`: where a process's share goes in its settings (`("air", "faults")`:
    `faults` of its `air` link); empty for the rig, which applies its own. `every_instance`:
    whether a fault that names no instance acts at each instance (the air: every RSU's link)
    or at the first only (the rig's own RSU)."""

    name: str
    program: str
    settings_key: tuple[str, ...]
    every_instance: bool
    summary: str

    def __str__(self) -> str:
        return self.name


RSU = Location(
    "rsu", "rsu-sim", ("faults",), False, "the rig's RSU: its SPaT and MAP before encoding"
)
AIR = Location("air", "rsu-sim", ("air", "faults"), True, "an RSU's air link: the bytes on v2x/air")
GNSS = Location(
    "gnss", "obu-sim", ("gnss", "faults"), False, "the OBU's GNSS fix to the warner: the bytes"
)
OBU = Location("obu", "obu-sim", ("faults",), False, "the OBU and the vehicle network")
RIG = Location("rig", "rig", (), False, "the rig itself: the warner's process and CPU")
LOCATIONS: tuple[Location, ...] = (RSU, AIR, GNSS, OBU, RIG)
"""Every location, in the order a run's plan lists them."""
LINKS: tuple[Location, ...] = (AIR, GNSS)
"""The locations of the link kinds: an emulated link's windowed faults (`LinkSettings`)."""


def location(name: str) -> Location:
    """The location called `name` (KeyError otherwise)."""
    return {loc.name: loc for loc in LOCATIONS}[name]


class FaultParams(StrictNumbers):
    """Base of every kind's own parameters: frozen, no unknown key, finite numbers only."""

    model_config = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False)


class NoParams(FaultParams):
    """A kind with nothing to set."""


class FaultSpec(StrictNumbers):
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


def instance_seed(seed: int, instance: str) -> int:
    """The seed of a fault of stream `seed` at one more instance of its location (an extra
    RSU's air link): a stream of its own, so two RSUs do not lose the same messages."""
    digest = hashlib.sha256(f"{seed}@{instance}".encode()).digest()
    return int.from_bytes(digest[:8], "little") >> 1


class Fault:
    """The base of every kind: one subclass per kind, with its parameters nested as `Params`
    (a `FaultParams`; `NoParams` by default), the locations it may be applied at (the first
    is its default), what its target names, whether it needs one, and a one-line summary.
    Built as `cls(spec, params, context)`: the spec, its validated parameters and what the
    location gives its kinds (`rsu_sim.faults.RsuContext`; None elsewhere)."""

    Params: ClassVar[type[FaultParams]] = NoParams
    locations: ClassVar[tuple[Location, ...]] = ()
    target: ClassVar[TargetKind] = "none"
    target_required: ClassVar[bool] = False
    summary: ClassVar[str] = ""

    def __init__(self, spec: FaultSpec, params: FaultParams, context: Any = None) -> None:
        self.spec = spec


class FaultError(ValueError):
    """A fault table that does not validate; the message is one line naming what is wrong."""


@dataclass(frozen=True, slots=True)
class Kind:
    """One registered kind: its name (the entry point's) and its class."""

    name: str
    cls: type[Fault]

    @property
    def params(self) -> type[FaultParams]:
        return self.cls.Params

    @property
    def locations(self) -> tuple[Location, ...]:
        return self.cls.locations

    @property
    def target(self) -> TargetKind:
        return self.cls.target

    @property
    def target_required(self) -> bool:
        return self.cls.target_required

    @property
    def summary(self) -> str:
        return self.cls.summary


@dataclass(frozen=True, slots=True)
class Place:
    """Where one fault acts: its location and, if it names one, the instance (None: the
    location's rule, `Location.every_instance`)."""

    location: Location
    instance: str | None = None


class FaultKinds:
    """The registry of kinds: every entry point of `rlrws.faults`, loaded one by one when
    asked for (`__getitem__`). The names come from the metadata alone, so listing them or
    naming an unknown one loads nothing."""

    def __init__(self, group: str = GROUP) -> None:
        self.group = group
        self._points: tuple[tuple[str, ...], dict[str, EntryPoint]] | None = None
        self._loaded: dict[tuple[str, str], Kind] = {}

    def _entry_points(self) -> dict[str, EntryPoint]:
        # read again when the path changes (a test's plugin folder put on it)
        path = tuple(sys.path)
        if self._points is None or self._points[0] != path:
            found: dict[str, EntryPoint] = {}
            for ep in entry_points(group=self.group):
                if ep.name in found and found[ep.name].value != ep.value:
                    raise FaultError(
                        f"fault kind {ep.name!r} registered twice: {found[ep.name].value} and "
                        f"{ep.value}"
                    )
                found[ep.name] = ep
            self._points = (path, found)
        return self._points[1]

    def names(self) -> list[str]:
        return sorted(self._entry_points())

    def __contains__(self, name: object) -> bool:
        return isinstance(name, str) and name in self._entry_points()

    def __getitem__(self, name: str) -> Kind:
        ep = self._entry_points()[name]
        key = (name, ep.value)
        if key not in self._loaded:
            cls = ep.load()
            if not (isinstance(cls, type) and issubclass(cls, Fault) and cls.locations):
                raise FaultError(
                    f"entry point {name!r} of {self.group} ({ep.value}) is not a fault kind "
                    "(a Fault subclass with its locations)"
                )
            self._loaded[key] = Kind(name, cls)
        return self._loaded[key]

    def kinds(self) -> list[Kind]:
        return [self[n] for n in self.names()]

    def kind(self, spec: FaultSpec, at: Sequence[Location] | None = None) -> Kind:
        """The registered kind of `spec`, applied at one of `at` (None: anywhere);
        FaultError naming it otherwise."""
        if spec.kind not in self:
            hint = did_you_mean(spec.kind, self.names()) or f" (kinds: {', '.join(self.names())})"
            raise FaultError(f"unknown fault kind {spec.kind!r}{hint}")
        kind = self[spec.kind]
        if at is not None and not set(kind.locations) & set(at):
            raise FaultError(
                f"unknown fault kind {spec.kind!r} at {'/'.join(map(str, at))}: it is applied "
                f"at {'/'.join(map(str, kind.locations))}"
            )
        return kind

    def place(self, spec: FaultSpec) -> Place:
        """Where `spec` acts: a link kind's target names the location and maybe an instance
        (`air`, `gnss`, `air:rsu-east`; none: the first of its locations); any other kind
        acts at its location."""
        kind = self.kind(spec)
        if kind.target != "link" or spec.target is None:
            return Place(kind.locations[0])
        names = [loc.name for loc in kind.locations]
        where, sep, instance = str(spec.target).partition(":")
        if isinstance(spec.target, bool | int) or where not in names or (sep and not instance):
            raise FaultError(
                f"fault {spec.kind!r}: target {spec.target!r} is not a link ({', '.join(names)}, "
                "or one instance of it: air:<RSU name>)"
            )
        return Place(location(where), instance or None)

    def check(self, spec: FaultSpec, at: Sequence[Location] | None = None) -> FaultParams:
        """The spec's validated parameters, or FaultError in one line naming the kind, the
        unknown parameter or the bad value; `at`: the locations the caller applies."""
        kind = self.kind(spec, at)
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
        if kind.target == "link":
            self.place(spec)
        try:
            return kind.params.model_validate(spec.params)
        except ValidationError as err:
            message = validation_message(err, spec.params, kind.params, "params")
            raise FaultError(f"fault {spec.kind!r}: {message}") from None

    def validate(
        self, specs: Iterable[FaultSpec], at: Sequence[Location] | None = None
    ) -> tuple[FaultSpec, ...]:
        """`specs` unchanged if each validates at one of `at` (for a settings validator)."""
        specs = tuple(specs)
        for spec in specs:
            self.check(spec, at)
        return specs

    def build(
        self, spec: FaultSpec, context: Any = None, at: Sequence[Location] | None = None
    ) -> Any:
        """The apply object of one spec (validated here): `cls(spec, params, context)`."""
        params = self.check(spec, at)
        return self[spec.kind].cls(spec, params, context)


KINDS = FaultKinds()
"""Every registered kind: what a scenario's `[[faults]]` may name, and what each process
validates its own faults against (at its location)."""
