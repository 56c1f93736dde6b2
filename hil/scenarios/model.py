"""The scenario file model: everything one run of the rig fixes, validated at load time.

Distances are to the vehicle's own stop bar (front bumper), in metres, positive upstream.
Times are scenario seconds (t = 0 is `utc_t0`). Unknown keys are errors (extra="forbid"),
and so is every number that is not finite (NaN, infinities), the free tables of driver
parameters and warner settings included: a bad number is refused here, naming its key, and not
deep in a run.
"""

from __future__ import annotations

import math
import operator
from collections.abc import Callable, Mapping
from datetime import datetime
from typing import Annotated, Any, Literal

from pydantic import (
    Field,
    TypeAdapter,
    ValidationError,
    ValidationInfo,
    field_validator,
    model_validator,
)

from hil.faults import ALL_KINDS
from hil.scenarios.driver_params import DEFAULT_DRIVER, check_driver, unaided
from hil.scenarios.flows import FlowSpec, flow_ids
from hil.scenarios.metric_names import is_metric_name, metric_kind
from hil.scenarios.signal import SignalPlan
from hil.scenarios.vehicle_params import KraussParams, LegName
from hil.scenarios.vehicle_params import StrictModel as _Strict
from hil.scenarios.warners import NO_WARNER, check_warner
from hil.world.reference import INTERSECTION_ID, LEGS
from rlrws.app.settings import WarnerAppSettings
from rlrws.bus.link import DEFAULT_LATENCY_S, LinkSettings
from rlrws.bus.mcap_format import check_recordable
from rlrws.common.input_errors import validation_message
from rlrws.core.registry import warner_settings
from rlrws.messages.faults import RSU, FaultError, FaultSpec, Location, stream_seed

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
    """Which simulated driver controls the ego and its parameters: a driver of the table
    (`hil.scenarios.driver_params.DRIVERS`; its class in hil.sim.drivers)."""

    name: str = DEFAULT_DRIVER
    params: dict[str, float | bool | str] = Field(default_factory=dict)

    @field_validator("name")
    @classmethod
    def _known(cls, name: str) -> str:
        return check_driver(name)

    @field_validator("params", mode="before")
    @classmethod
    def _finite(cls, value: Any) -> Any:
        check_finite_numbers(value)  # before the union, which would give one error per type
        return value

    def unaided(self) -> DriverSpec:
        """This driver without a display (`hil.scenarios.driver_params.unaided`): the
        attentive `human` with this driver's reaction time and sight distance, or the driver
        itself if it never acts on the display."""
        name, params = unaided(self.name, self.params)
        return DriverSpec(name=name, params=params)


MIN_RSU_DISTANCE_M = 1000.0
"""An extra RSU's intersection is at least this far from the rig's junction: its lanes are the
junction's own (1000 m legs) moved, so they reach at most to the junction, never onto the
ego's approach in the ego's direction."""


class RsuSpec(_Strict):
    """One more roadside unit, of another intersection: the rig's junction moved `east_m` and
    `north_m` (x east, y north, as the network's nodes) with its own id and signal plan. It is
    heard over the same air link as the rig's own RSU; no vehicle drives through it."""

    name: str = Field(
        pattern=r"^rsu-[a-z0-9][a-z0-9-]*$",
        description="its process and node name (rsu-..., not rsu-sim)",
    )
    intersection_id: int = Field(ge=0, le=65535)
    east_m: float = 0.0
    north_m: float = 0.0
    signal: SignalPlan

    @model_validator(mode="after")
    def _check(self) -> RsuSpec:
        if self.name == "rsu-sim":
            raise ValueError("name rsu-sim is the rig's own RSU")
        if self.intersection_id == INTERSECTION_ID:
            raise ValueError(f"intersection_id {INTERSECTION_ID} is the rig's junction's")
        distance_m = math.hypot(self.east_m, self.north_m)
        if distance_m < MIN_RSU_DISTANCE_M:
            raise ValueError(
                f"the intersection is {distance_m:.0f} m from the rig's junction: at least "
                f"{MIN_RSU_DISTANCE_M:.0f} m, or its lanes lie on the junction's"
            )
        _check_groups(self.signal, "signal")
        return self


def _check_groups(plan: SignalPlan, where: str) -> None:
    """ValueError unless the plan covers the network's signal groups once each."""
    groups = {leg.signal_group for leg in LEGS.values()}
    if plan.signal_groups != groups:
        raise ValueError(
            f"{where}.phases must cover the network's signal groups {sorted(groups)} once "
            f"each (got {sorted(plan.signal_groups)})"
        )


class CheckTypeError(TypeError):
    """A check's value is not of its limit's kind: a boolean against a number, or not a
    number or boolean at all (the message names the check, the value and the limit)."""


_OPS: dict[str, Callable[[Any, Any], bool]] = {
    "<": operator.lt,
    "<=": operator.le,
    ">": operator.gt,
    ">=": operator.ge,
    "==": operator.eq,
    "!=": operator.ne,
}


class Check(_Strict):
    """One acceptance criterion: `metric op limit` on the run's metrics.

    Booleans and numbers never compare with each other: Python would take True for 1, so
    `collision <= 0.5` would pass on no collision and `stopped_before_bar >= 1` on a stop. A
    true or false limit takes == or != only, a metric that is true or false
    (`hil.scenarios.metric_names.BOOLEAN_METRICS`) takes a true or false limit, one that is a
    number a number, and one that names the run (`TEXT_METRICS`) no check at all; all of this
    is refused when the check is loaded. A value of the wrong kind at evaluation (a metric
    file written elsewhere) raises CheckTypeError."""

    name: str = Field(min_length=1)
    metric: str = Field(pattern=r"^[a-z][a-z0-9_.]*$")
    op: CheckOp
    limit: float | bool

    @model_validator(mode="after")
    def _kinds(self) -> Check:
        flag = isinstance(self.limit, bool)
        limit = str(self.limit).lower() if flag else f"{self.limit:g}"
        where = f"check {self.name!r} ({self.metric} {self.op} {limit})"
        if flag and self.op not in ("==", "!="):
            raise ValueError(f"{where}: a true or false limit takes == or !=, not {self.op}")
        kind = metric_kind(self.metric)
        if kind == "text":
            raise ValueError(f"{where}: {self.metric} names the run; no check compares it")
        if kind == "boolean" and not flag:
            raise ValueError(f"{where}: {self.metric} is true or false; give limit = true or false")
        if kind == "number" and flag:
            raise ValueError(f"{where}: {self.metric} is a number; give a number limit")
        return self

    def passes(self, value: float | bool) -> bool:
        """Whether `value op limit` holds; CheckTypeError if the value is not of the
        limit's kind."""
        numeric = isinstance(value, int | float) and not isinstance(value, bool)
        if not (isinstance(value, bool) if isinstance(self.limit, bool) else numeric):
            raise CheckTypeError(
                f"check {self.name!r}: {self.metric} = {value!r} does not compare with "
                f"limit {self.limit!r}"
            )
        return bool(_OPS[self.op](value, self.limit))


class FaultTable(_Strict):
    """One `[[faults]]` table: a kind (`hil.faults.ALL_KINDS`, the registered kinds), its
    window in scenario seconds (no duration_s: until the end), its target where the kind
    takes one (a link kind's may name one RSU's air link, `air:rsu-east`) and the kind's own
    parameters (`params`, validated by the kind's `Params`). Validating it loads the kind's
    class and nothing of the process that applies it."""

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
        except FaultError as err:
            raise ValueError(str(err)) from None
        return self

    def spec(self, seed: int) -> FaultSpec:
        return FaultSpec(**self.model_dump(), seed=seed)


class Scenario(_Strict):
    """One run: network, signal plan, time origin, vehicles, flows, driver, warner, link,
    checks."""

    name: str = Field(pattern=r"^[a-z0-9][a-z0-9-]*$")
    description: str
    builtin_order: int | None = Field(
        None,
        ge=0,
        description="a built-in scenario's place in the built-in set, which the suite runs and "
        "reports in this order (hil.scenarios.loader.BUILTIN_SCENARIOS); no effect on a run",
    )
    network: Literal["csah18-csah21"] = "csah18-csah21"
    signal: SignalPlan
    utc_t0: datetime
    duration_s: float = Field(gt=0, le=MAX_DURATION_S)
    seed: Seed = 0
    ego: EgoSpec = EgoSpec()
    vehicles: list[VehicleSpec] = Field(default_factory=list)
    flows: list[FlowSpec] = Field(
        default_factory=list,
        description="traffic by rate, with a connected share (hil.scenarios.flows)",
    )
    driver: DriverSpec = DriverSpec()
    warner: str = Field("rlrws", description="a registered warner, or none (hil.scenarios.warners)")
    link: LinkSettings = Field(
        default_factory=lambda: LinkSettings(latency_s=DEFAULT_LATENCY_S),
        description="the emulated link of the V2X air and the GNSS fix; the rig writes the keys "
        "the scenario sets into the processes' configs (the default sets latency_s)",
    )
    warner_settings: dict[str, Any] = Field(
        default_factory=dict,
        description="overrides of the warner core's settings, validated at load by the settings "
        "model of the scenario's warner (its plugin's, e.g. the proposed warner's "
        "{ mpc = { ref_decel_mps2 = 1.0 } }, rlrws.proposed.settings)",
    )
    warner_app: dict[str, Any] = Field(
        default_factory=dict,
        description="overrides of the warner process's own settings (rlrws.app.settings: its "
        "tables other than node and warner, e.g. { spat_timing = { lag_bound_s = 1.2 } }, "
        "{ monitor = { end_jump_s = 1.0 } } or "
        "{ staleness = { spat_clock_tolerance_s = 0.4 } }), validated at load",
    )
    radar_range_m: float = Field(150.0, gt=0)
    v2x_range_m: float = Field(500.0, gt=0)
    v2v_range_m: float = Field(500.0, gt=0)
    lead_info: Literal["radar", "none"] = "radar"
    rsus: list[RsuSpec] = Field(
        default_factory=list,
        description="more RSUs the OBU hears, each of another intersection (`[[rsus]]`)",
    )
    v2x_security: Literal["unsigned", "signed"] = Field(
        "unsigned",
        description="signed: the run gets a test PKI, the RSU and OBU sign their V2X (IEEE "
        "1609.2) and the warner requires valid signatures; unsigned: bare frames",
    )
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
            warner_settings({**value, "algorithm": algorithm})
        except ValidationError as err:
            raise ValueError(validation_message(err, value)) from None
        return value

    @field_validator("warner_app")
    @classmethod
    def _valid_warner_app(cls, value: dict[str, Any]) -> dict[str, Any]:
        return check_warner_app(value)

    @field_validator("utc_t0")
    @classmethod
    def _aware(cls, value: datetime) -> datetime:
        if value.tzinfo is None or value.utcoffset() is None:
            raise ValueError("utc_t0 needs a time zone, e.g. 2026-06-15T14:30:00Z")
        return value

    @model_validator(mode="after")
    def _check(self) -> Scenario:
        _check_groups(self.signal, "signal")
        try:  # the recorder stamps every message utc_t0 + t; SUMO's clock counts from 0
            check_recordable(self.utc_t0, self.duration_s)
        except ValueError as err:
            raise ValueError(f"utc_t0 to the run's end: {err}") from None
        for what in ("name", "intersection_id"):
            values = [getattr(r, what) for r in self.rsus]
            if len(set(values)) != len(values):
                raise ValueError(f"rsus: two RSUs with one {what}")
        if "ego" in self.vehicle_ids():
            raise ValueError("no other vehicle may be called 'ego'")
        self._check_flows()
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
            place = ALL_KINDS.place(fault.spec(0))
            known = self.instances(place.location)
            if place.instance is not None and place.instance not in known:
                raise ValueError(
                    f"faults[{k}] ({fault.kind}): target {fault.target!r} names no "
                    f"{place.location.name} of this run ({', '.join(known)})"
                )
        if self.ego.depart_s >= self.duration_s:
            raise ValueError(
                f"ego.depart_s {self.ego.depart_s} is not before duration_s {self.duration_s}"
            )
        return self

    def _check_flows(self) -> None:
        ids = flow_ids(self.flows)
        if len(set(ids)) != len(ids):
            raise ValueError(f"flow ids collide: {sorted({x for x in ids if ids.count(x) > 1})}")
        for fid, flow in zip(ids, self.flows, strict=True):
            if flow.begin_s >= self.duration_s:
                raise ValueError(
                    f"flow {fid!r}: begin_s {flow.begin_s} is not before duration_s "
                    f"{self.duration_s}"
                )
            clash = [v for v in ["ego", *self.vehicle_ids()] if v.startswith(f"{fid}.")]
            if clash:
                raise ValueError(f"vehicle ids {clash} collide with the ids of flow {fid!r}")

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

    def instances(self, location: Location) -> tuple[str, ...]:
        """The names of the run's processes that apply `location`'s faults: the one named as
        its program (`rsu-sim`, `obu-sim`, the rig) and, where RSUs apply it, each of
        `rsus` (an extra RSU's `rsu-sim` process, `hil.run.participants.extra_rsu`)."""
        extra = tuple(r.name for r in self.rsus) if location.program == RSU.program else ()
        return (location.program, *extra)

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


def check_warner_app(value: Mapping[str, Any]) -> dict[str, Any]:
    """`value` if it is valid as overrides of the warner process's settings
    (`WarnerAppSettings`); ValueError naming what is wrong. `node` and `warner` are the rig's
    and the scenario's `warner`/`warner_settings`: not overridden here."""
    own = sorted({"node", "warner"} & set(value))
    if own:
        raise ValueError(f"{', '.join(own)}: set by the rig and the scenario's warner fields")
    check_finite_numbers(dict(value))
    try:
        WarnerAppSettings.model_validate({"node": {"name": "rlrws-warner"}, **value})
    except ValidationError as err:
        raise ValueError(validation_message(err, value, WarnerAppSettings)) from None
    return dict(value)


def _merge(base: Mapping[str, Any], extra: Mapping[str, Any]) -> dict[str, Any]:
    out = dict(base)
    for key, value in extra.items():
        old = out.get(key)
        if isinstance(old, Mapping) and isinstance(value, Mapping):
            out[key] = _merge(old, value)
        else:
            out[key] = value
    return out
