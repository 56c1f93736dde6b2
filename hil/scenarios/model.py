"""The scenario file model: everything one run of the rig fixes, validated at load time.

Distances are to the vehicle's own stop bar (front bumper), in metres, positive upstream.
Times are scenario seconds (t = 0 is `utc_t0`). Unknown keys are errors (extra="forbid"),
and so is every number that is not finite (NaN, infinities), the free tables of driver
parameters and warner settings included: a bad number is refused here, naming its key, and not
deep in a run.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from datetime import datetime
from typing import Annotated, Any, Literal

from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    TypeAdapter,
    ValidationError,
    ValidationInfo,
    field_validator,
    model_validator,
)

from hil.faults import ALL_KINDS
from hil.scenarios.metric_names import is_metric_name
from hil.scenarios.signal import SignalPlan
from hil.scenarios.warners import NO_WARNER, check_warner
from hil.world.reference import LEGS
from rlrws.bus.link import LinkSettings
from rlrws.bus.link_faults import link_target
from rlrws.core.settings import WarnerSettings
from rlrws.messages.faults import FaultError, FaultSpec, stream_seed

DriverName = Literal[
    "compliant", "ignore-until", "reaction-delay", "partial", "sumo-default", "red-runner"
]
LegName = Literal["south", "east", "north", "west"]
Role = Literal["lead", "platoon", "queue", "cross", "other"]
CheckOp = Literal["<", "<=", ">", ">=", "==", "!="]

SEED_LIMIT = 2**31
"""Seeds are 0 <= seed < 2^31: SUMO reads `--seed` as a C int (2^31 is a command-line error)
and NumPy's generators take no negative seed."""
Seed = Annotated[int, Field(ge=0, lt=SEED_LIMIT)]
MAX_DURATION_S = 3600.0
"""The longest run: an hour of 0.1 s steps, the trajectory of each held in memory."""


def check_seed(seed: int) -> int:
    """`seed` if SUMO and NumPy both take it, else ValueError saying the range."""
    try:
        return TypeAdapter(Seed).validate_python(seed)
    except ValidationError:
        raise ValueError(f"seed must be 0 <= seed < 2^31 ({SEED_LIMIT}), got {seed}") from None


def check_finite_numbers(value: Any, where: str = "") -> None:
    """ValueError naming the first number in a nested table that is NaN or infinite."""
    if isinstance(value, float) and not math.isfinite(value):
        raise ValueError(f"{where or 'value'}: {value} is not a finite number")
    if isinstance(value, Mapping):
        for key, item in value.items():
            check_finite_numbers(item, f"{where}.{key}" if where else str(key))
    elif isinstance(value, list | tuple):
        for k, item in enumerate(value):
            check_finite_numbers(item, f"{where}[{k}]")


class _Strict(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False)


class KraussParams(_Strict):
    """SUMO Krauss vType parameters. Desired speed = min(max_speed, lane speed * speed_factor)."""

    accel_mps2: float = Field(2.6, gt=0)
    decel_mps2: float = Field(4.5, gt=0)
    emergency_decel_mps2: float = Field(9.0, gt=0)
    sigma: float = Field(0.0, ge=0, le=1, description="driver imperfection (dawdling)")
    tau_s: float = Field(1.0, gt=0, description="desired time headway")
    min_gap_m: float = Field(2.5, ge=0)
    length_m: float = Field(5.0, gt=0)
    max_speed_mps: float = Field(30.0, gt=0)
    speed_factor: float = Field(1.0, gt=0)
    drive_after_yellow_s: float | None = Field(
        None,
        ge=0,
        description="SUMO jmDriveAfterYellowTime: keep driving through a yellow that has lasted "
        "less than this (a driver who does not stop for yellow)",
    )

    @model_validator(mode="after")
    def _decels(self) -> KraussParams:
        if self.emergency_decel_mps2 < self.decel_mps2:
            raise ValueError("emergency_decel_mps2 must be >= decel_mps2")
        return self


class EgoSpec(_Strict):
    """The vehicle under test. It always enters from the south (signal group 2)."""

    depart_s: float = Field(0.0, ge=0)
    distance_to_stop_bar_m: float = Field(800.0, gt=0)
    speed_mps: float = Field(24.6, ge=0)
    lane: Literal[0, 1] = 0
    connected: bool = True
    krauss: KraussParams = KraussParams()
    keep_safe_gap: bool = Field(
        False,
        description="True: SUMO caps the driver's commanded speed at Krauss's safe speed behind "
        "the vehicle ahead (a driver who sees the car ahead); False: commands pass unchanged, "
        "so a bad command can rear-end the lead (the paper's pure driver model)",
    )


class VehicleSpec(_Strict):
    """Another vehicle. All drive straight through from their leg."""

    id: str | None = Field(None, pattern=r"^[A-Za-z0-9_.-]+$")
    role: Role
    leg: LegName = "south"
    lane: Literal[0, 1] = 0
    depart_s: float = Field(0.0, ge=0)
    distance_to_stop_bar_m: float = Field(gt=0)
    speed_mps: float = Field(ge=0)
    connected: bool = False
    krauss: KraussParams = KraussParams()


class DriverSpec(_Strict):
    """Which simulated driver controls the ego and its parameters (see hil.drivers)."""

    name: DriverName = "compliant"
    params: dict[str, float | bool | str] = Field(default_factory=dict)

    @field_validator("params", mode="before")
    @classmethod
    def _finite(cls, value: Any) -> Any:
        check_finite_numbers(value)  # before the union, which would give one error per type
        return value


class Check(_Strict):
    """One acceptance criterion: `metric op limit` on the run's metrics."""

    name: str = Field(min_length=1)
    metric: str = Field(pattern=r"^[a-z][a-z0-9_.]*$")
    op: CheckOp
    limit: float | bool

    def passes(self, value: float | bool) -> bool:
        ops = {
            "<": value < self.limit,
            "<=": value <= self.limit,
            ">": value > self.limit,
            ">=": value >= self.limit,
            "==": value == self.limit,
            "!=": value != self.limit,
        }
        return bool(ops[self.op])


class FaultTable(_Strict):
    """One `[[faults]]` table: a kind (`hil.faults.ALL_KINDS`), its window in scenario
    seconds (no duration_s: until the end), its target where the kind takes one and the
    kind's own parameters (`params`, validated by the kind's model)."""

    kind: str = Field(min_length=1)
    start_s: float = Field(0.0, ge=0)
    duration_s: float | None = Field(None, gt=0)
    target: int | str | None = None
    params: dict[str, Any] = Field(default_factory=dict)

    @model_validator(mode="after")
    def _kind(self) -> FaultTable:
        check_finite_numbers(self.params, "params")
        spec = self.spec(0)
        try:
            ALL_KINDS.check(spec)
            if ALL_KINDS[spec.kind].lives == "link":
                link_target(spec)
        except FaultError as err:
            raise ValueError(str(err)) from None
        return self

    def spec(self, seed: int) -> FaultSpec:
        return FaultSpec(**self.model_dump(), seed=seed)


class Scenario(_Strict):
    """One run: network, signal plan, time origin, vehicles, driver, warner, link, checks."""

    name: str = Field(pattern=r"^[a-z0-9][a-z0-9-]*$")
    description: str
    network: Literal["csah18-csah21"] = "csah18-csah21"
    signal: SignalPlan
    utc_t0: datetime
    duration_s: float = Field(gt=0, le=MAX_DURATION_S)
    seed: Seed = 0
    ego: EgoSpec = EgoSpec()
    vehicles: list[VehicleSpec] = Field(default_factory=list)
    driver: DriverSpec = DriverSpec()
    warner: str = Field("rlrws", description="a registered warner, or none (hil.scenarios.warners)")
    link: LinkSettings = Field(
        default_factory=lambda: LinkSettings(latency_s=0.150),
        description="the emulated link of the V2X air and the GNSS fix; the rig writes the keys "
        "the scenario sets into the processes' configs (the default sets latency_s)",
    )
    warner_settings: dict[str, Any] = Field(
        default_factory=dict,
        description="overrides of the warner core's settings (rlrws.core.settings.WarnerSettings, "
        "e.g. { mpc = { ref_decel_mps2 = 1.0 } }), validated at load",
    )
    radar_range_m: float = Field(150.0, gt=0)
    v2x_range_m: float = Field(500.0, gt=0)
    v2v_range_m: float = Field(500.0, gt=0)
    lead_info: Literal["radar", "none"] = "radar"
    acceptance: list[Check] = Field(default_factory=list)
    faults: list[FaultTable] = Field(
        default_factory=list, description="faults injected around the warner (docs/faults.md)"
    )

    @field_validator("link")
    @classmethod
    def _no_link_faults(cls, link: LinkSettings) -> LinkSettings:
        if link.faults:
            raise ValueError("declare link faults as [[faults]] tables, not in link")
        return link

    @field_validator("warner")
    @classmethod
    def _registered(cls, name: str) -> str:
        return check_warner(name)

    @field_validator("warner_settings")
    @classmethod
    def _valid_warner_settings(cls, value: dict[str, Any], info: ValidationInfo) -> dict[str, Any]:
        warner = info.data.get("warner", NO_WARNER)
        algorithm = "rlrws" if warner == NO_WARNER else warner
        check_finite_numbers(value)
        try:
            WarnerSettings.model_validate({**value, "algorithm": algorithm})
        except ValidationError as err:
            bad = "; ".join(f"{'.'.join(map(str, e['loc']))}: {e['msg']}" for e in err.errors())
            raise ValueError(bad) from None
        return value

    @field_validator("utc_t0")
    @classmethod
    def _aware(cls, value: datetime) -> datetime:
        if value.tzinfo is None or value.utcoffset() is None:
            raise ValueError("utc_t0 needs a time zone, e.g. 2026-06-15T14:30:00Z")
        return value

    @model_validator(mode="after")
    def _check(self) -> Scenario:
        groups = {leg.signal_group for leg in LEGS.values()}
        if self.signal.signal_groups != groups:
            raise ValueError(
                f"signal.phases must cover the network's signal groups {sorted(groups)} once "
                f"each (got {sorted(self.signal.signal_groups)})"
            )
        if "ego" in self.vehicle_ids():
            raise ValueError("no other vehicle may be called 'ego'")
        names = [c.name for c in self.acceptance]
        if len(set(names)) != len(names):
            raise ValueError("acceptance check names must be unique")
        for check in self.acceptance:
            if not is_metric_name(check.metric):
                raise ValueError(
                    f"acceptance check {check.name!r}: no metric {check.metric!r} "
                    "(hil.scenarios.metric_names lists them)"
                )
        for k, fault in enumerate(self.faults):
            if fault.start_s >= self.duration_s:
                raise ValueError(
                    f"faults[{k}] ({fault.kind}): start_s {fault.start_s} is not before "
                    f"duration_s {self.duration_s}"
                )
        if self.ego.depart_s >= self.duration_s:
            raise ValueError(
                f"ego.depart_s {self.ego.depart_s} is not before duration_s {self.duration_s}"
            )
        return self

    def with_warner_settings(self, overrides: Mapping[str, Any]) -> Scenario:
        """This scenario with `overrides` merged into its warner settings (a nested table
        merged key by key), validated as a scenario file's are."""
        merged = _merge(self.warner_settings, overrides)
        return Scenario.model_validate(
            {**self.model_dump(exclude_unset=True), "warner_settings": merged}
        )

    def fault_specs(self) -> tuple[FaultSpec, ...]:
        """The faults as the processes get them, each seeded from the scenario seed, its index
        and its kind (`stream_seed`): the same scenario and seed draw the same faults."""
        return tuple(f.spec(stream_seed(self.seed, k, f.kind)) for k, f in enumerate(self.faults))

    def vehicle_ids(self) -> list[str]:
        """Ids of `vehicles`, in order: the given id, else `<role><n>` counted per role."""
        counts: dict[str, int] = {}
        out: list[str] = []
        for v in self.vehicles:
            counts[v.role] = counts.get(v.role, 0) + 1
            out.append(v.id or f"{v.role}{counts[v.role]}")
        if len(set(out)) != len(out):
            dup = sorted({x for x in out if out.count(x) > 1})
            raise ValueError(f"vehicle ids collide: {dup}")
        return out


def _merge(base: Mapping[str, Any], extra: Mapping[str, Any]) -> dict[str, Any]:
    out = dict(base)
    for key, value in extra.items():
        old = out.get(key)
        if isinstance(old, Mapping) and isinstance(value, Mapping):
            out[key] = _merge(old, value)
        else:
            out[key] = value
    return out
