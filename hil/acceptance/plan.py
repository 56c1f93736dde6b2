"""An acceptance plan: the requirements a warner must meet before a field test
(`rlrws-hil accept PLAN`, docs/acceptance.md).

A plan is TOML: a name, a description and `[[requirements]]`, each with an id, a text, a
rationale, what verifies it (`scenarios`: built-in names or scenario files, run in `mode`;
`replays`: recordings replayed into the warner under test; `faults`: `[[faults]]` tables, each
added alone to each of the scenarios for a run of its own; `drivers`: the simulated drivers,
name and params as a scenario's `[driver]`, each driving every one of those runs, none: each
scenario's own) and its pass criteria on the
evidence's metrics (`metrics.json` of a run, `fault.<key>` the run's entry for the added
fault, `replay.json` of a replay), in the form of a scenario's `[[acceptance]]` checks. It
is validated whole when it is loaded: an unknown key, scenario, fault kind or metric, a
duplicate id or a requirement verified by nothing is an error naming the plan and the
requirement, before anything runs. Built-in plans live in `hil/acceptance/plans/`.
"""

from __future__ import annotations

import hashlib
import tomllib
from pathlib import Path
from typing import Literal

from pydantic import ConfigDict, Field, ValidationError, field_validator, model_validator

from hil.scenarios.loader import (
    ScenarioError,
    load_scenario,
    with_driver,
    with_fault,
)
from hil.scenarios.metric_names import FAULT_OUTCOME_METRICS, is_metric_name
from hil.scenarios.model import Check, DriverSpec, FaultTable
from rlrws.common.input_errors import did_you_mean, validation_message
from rlrws.common.settings_file import StrictNumbers
from rlrws.common.toml_text import loads_toml

PLANS_DIR = Path(__file__).with_name("plans")
BUILTIN_PLANS = tuple(sorted(p.stem for p in PLANS_DIR.glob("*.toml")))
SCENARIO_EXTRA_METRICS = ("acceptance.passed",)
"""What a run criterion may name besides `hil.scenarios.metric_names`: the verdict of the
scenario's own checks."""
REPLAY_METRICS = (
    "decisions",
    "max_abs_du",
    "color_agreement",
    "status_agreement",
    "first_warning_shift_s",
)
"""What a replay criterion may name (`replay.json`, `hil.recordings.warner_replay`): numbers
all, so a replay criterion with a true or false limit is refused."""
FAULT = "fault"
"""A fault requirement's criteria name `fault.<key>`: the added fault's entry in the run's
`faults` (`hil.scenarios.metric_names.FAULT_OUTCOME_METRICS`)."""


class PlanError(ValueError):
    """A plan that cannot be read or does not validate (names the plan and the field)."""


class Requirement(StrictNumbers):
    """One requirement: what it asks, why, what verifies it and when it passes."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    id: str = Field(pattern=r"^[A-Z][A-Z0-9]*(-[A-Z0-9]+)*$")
    text: str = Field(min_length=1)
    rationale: str = Field(min_length=1)
    scenarios: tuple[str, ...] = ()
    mode: Literal["lockstep", "realtime"] = "lockstep"
    replays: tuple[str, ...] = ()
    faults: tuple[FaultTable, ...] = ()
    drivers: tuple[DriverSpec, ...] = ()
    """Each scenario (with each fault) runs once with each of these drivers; none: with the
    scenario's own."""
    criteria: tuple[Check, ...] = Field(min_length=1)

    @model_validator(mode="after")
    def _verified(self) -> Requirement:
        if not self.scenarios and not self.replays:
            raise ValueError(f"{self.id}: verified by nothing (give scenarios or replays)")
        if self.scenarios and self.replays:
            raise ValueError(f"{self.id}: scenarios and replays need requirements of their own")
        if self.faults and not self.scenarios:
            raise ValueError(f"{self.id}: faults are added to scenarios: give scenarios")
        if self.drivers and not self.scenarios:
            raise ValueError(f"{self.id}: drivers drive scenarios: give scenarios")
        for check in self.criteria:
            if not self._knows(check.metric):
                raise ValueError(f"{self.id}: criterion {check.name!r}: no metric {check.metric!r}")
            if self.replays and isinstance(check.limit, bool):
                raise ValueError(
                    f"{self.id}: criterion {check.name!r}: {check.metric} is a number; "
                    "give a number limit"
                )
        return self

    def _knows(self, metric: str) -> bool:
        if self.replays:
            return metric in REPLAY_METRICS
        head, _, key = metric.partition(".")
        if head == FAULT:
            return bool(self.faults) and key in FAULT_OUTCOME_METRICS
        return is_metric_name(metric) or metric in SCENARIO_EXTRA_METRICS


class Plan(StrictNumbers):
    """A named list of requirements with unique ids."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    name: str = Field(min_length=1)
    description: str = Field(min_length=1)
    requirements: tuple[Requirement, ...] = Field(min_length=1)

    @field_validator("requirements")
    @classmethod
    def _unique(cls, value: tuple[Requirement, ...]) -> tuple[Requirement, ...]:
        ids = [r.id for r in value]
        twice = sorted({i for i in ids if ids.count(i) > 1})
        if twice:
            raise ValueError(f"requirement ids given twice: {twice}")
        return value


def plan_path(name_or_path: str) -> Path:
    """A built-in plan's file, or the path as given."""
    if name_or_path in BUILTIN_PLANS:
        return PLANS_DIR / f"{name_or_path}.toml"
    return Path(name_or_path)


def load_plan(name_or_path: str) -> tuple[Plan, str]:
    """The plan and the sha256 of its file; PlanError naming the file and what is wrong,
    scenarios that do not load and recordings that are missing included."""
    path = plan_path(name_or_path)
    try:
        data = path.read_bytes()
    except OSError as err:
        hint = did_you_mean(str(name_or_path), BUILTIN_PLANS)
        known = ", ".join(BUILTIN_PLANS)
        raise PlanError(
            f"cannot read plan {path}: {err.strerror}{hint} (built-in: {known})"
        ) from None
    try:
        raw = loads_toml(data.decode("utf-8"))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as err:
        raise PlanError(f"plan {path} is not valid TOML: {err}") from None
    try:
        plan = Plan.model_validate(raw)
    except ValidationError as err:
        raise PlanError(f"invalid plan {path}: {validation_message(err, raw, Plan)}") from None
    for req in plan.requirements:
        for name in req.scenarios:
            try:
                scenario = load_scenario(resolve(name, path))
                for fault in req.faults:
                    with_fault(scenario, fault.model_dump(), f"{name} + {fault.kind}")
                for driver in req.drivers:
                    with_driver(scenario, driver, f"{name} driven by {driver.name}")
            except ScenarioError as err:
                raise PlanError(f"plan {path}, {req.id}: {err}") from None
        for recording in req.replays:
            if not Path(resolve(recording, path)).is_file():
                raise PlanError(f"plan {path}, {req.id}: no recording {recording}")
    return plan, hashlib.sha256(data).hexdigest()


def resolve(name: str, plan_file: Path) -> str:
    """A scenario or recording named in a plan: a file relative to the plan's folder, a
    built-in scenario name as it is."""
    if name.endswith((".toml", ".mcap")) and not Path(name).is_absolute():
        return str(plan_file.parent / name)
    return name
