"""The campaign file: which scenarios, warners and drivers, which factors, which design.

A factor names any scenario field by its dotted path into the scenario's data (`link.latency_s`,
`driver.params.delay_s`, `vehicles[0].speed_mps`, `faults[0].params.offset_s`, `seed`); its
values are a list, a range with a step (stop included) or a distribution. Unknown keys and bad
values are errors naming the key (extra="forbid"); whether a path exists on a scenario, and
whether the scenario takes a value, is checked when the points are planned (`hil.campaign.points`).
"""

from __future__ import annotations

import math
import re
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

from hil.scenarios.driver_params import check_driver
from hil.scenarios.loader import BUILTIN_SCENARIOS
from hil.scenarios.warners import check_warner
from rlrws.common.input_errors import did_you_mean, validation_message
from rlrws.common.settings_file import StrictNumbers
from rlrws.common.toml_text import loads_toml

BUILTIN_DIR = Path(__file__).resolve().parent / "builtin"
Scalar = bool | int | float | str
PATH_PATTERN = r"^[A-Za-z_][A-Za-z0-9_]*(\[[0-9]+\])*(\.[A-Za-z_][A-Za-z0-9_]*(\[[0-9]+\])*)*$"
"""A dotted path: names joined by `.`, each with optional `[index]`es."""


MAX_POINTS = 100_000
"""The most points a campaign plans, as `Design.count` takes at most: a point is a run of a
few seconds to a minute, so 100,000 are days of a cluster, and each is planned (validated)
and held in memory before the first starts; a grid of two 10,000-value ranges (10^8 points)
is refused at load, not after minutes of planning."""


class CampaignError(ValueError):
    """A campaign file could not be loaded or planned; the message says what and where."""


class _Strict(StrictNumbers):
    model_config = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False)


class Range(_Strict):
    """`start`, `start + step`, ... up to `stop` included (within a millionth of a step)."""

    start: float
    stop: float
    step: float = Field(gt=0)

    @model_validator(mode="after")
    def _order(self) -> Range:
        if self.stop < self.start:
            raise ValueError(f"stop {self.stop} is below start {self.start}")
        if (self.stop - self.start) / self.step > 10_000:
            raise ValueError("a range of more than 10,000 values")
        return self

    @property
    def count(self) -> int:
        return math.floor((self.stop - self.start) / self.step + 1e-6) + 1

    def values(self) -> list[float]:
        return [round(self.start + k * self.step, 9) for k in range(self.count)]


class Distribution(_Strict):
    """A continuous factor for the random and Latin-hypercube designs: `uniform` on
    [low, high), `loguniform` (uniform in log), or `normal` (mean, std). `integer` rounds."""

    distribution: Literal["uniform", "loguniform", "normal"]
    low: float | None = None
    high: float | None = None
    mean: float | None = None
    std: float | None = Field(None, gt=0)
    integer: bool = False

    @model_validator(mode="after")
    def _params(self) -> Distribution:
        if self.distribution == "normal":
            if (
                self.mean is None
                or self.std is None
                or self.low is not None
                or self.high is not None
            ):
                raise ValueError("a normal distribution takes mean and std (only)")
        else:
            if (
                self.low is None
                or self.high is None
                or self.mean is not None
                or self.std is not None
            ):
                raise ValueError(f"a {self.distribution} distribution takes low and high (only)")
            if self.high <= self.low:
                raise ValueError(f"high {self.high} is not above low {self.low}")
            if self.distribution == "loguniform" and self.low <= 0:
                raise ValueError("a loguniform distribution needs low > 0")
        return self


Factor = Annotated[list[Scalar], Field(min_length=1)] | Range | Distribution


class _Values(_Strict):
    values: Annotated[list[Scalar], Field(min_length=1)]


class Design(_Strict):
    """`grid`: every combination of the factors' values; `random`: `count` points drawn
    independently; `lhs`: a Latin hypercube of `count` points. Both seeded."""

    kind: Literal["grid", "random", "lhs"] = "grid"
    count: int | None = Field(None, gt=0, le=100_000)
    seed: int = Field(0, ge=0)

    @model_validator(mode="after")
    def _count(self) -> Design:
        if self.kind == "grid" and self.count is not None:
            raise ValueError("a grid takes no count: it has every combination")
        if self.kind != "grid" and self.count is None:
            raise ValueError(f"a {self.kind} design needs a count")
        return self


MAX_BISECTIONS = 30
"""The most halvings a search makes per group, each a run: 30 narrow its range a billion
times, finer than any factor's meaning; more could go below the spacing of floats there, where
a bisection no longer narrows and would run forever."""


class Search(_Strict):
    """Bisect `factor` between `low` (expected to pass) and `high` (expected to fail) until
    the two are within `tolerance`: the largest value at which the acceptance check named
    `check` still passes, per scenario, warner and driver (and per value of each factor in
    `per`, e.g. a fault's kind). The other factors keep the scenario's values."""

    factor: str = Field(pattern=PATH_PATTERN)
    check: str = Field(min_length=1)
    low: float
    high: float
    tolerance: float = Field(gt=0)
    per: list[str] = Field(default_factory=list)

    @model_validator(mode="after")
    def _bounds(self) -> Search:
        if self.high <= self.low:
            raise ValueError(f"high {self.high} is not above low {self.low}")
        if not (self.high - self.low) / self.tolerance <= 2**MAX_BISECTIONS:
            raise ValueError(
                f"tolerance {self.tolerance} takes more than {MAX_BISECTIONS} bisections "
                f"of [{self.low}, {self.high}] (at most a {2**MAX_BISECTIONS:,}th of it)"
            )
        return self


class Case(_Strict):
    """A named set of scenario fields, each by its dotted path, applied before the factors:
    every case runs with every assignment of the design. A value is anything a scenario file
    takes there, a table or a list of tables too (`faults = [{ kind = ..., params = ... }]`),
    so one case can be a fault kind with its own parameters, which a factor cannot."""

    name: str = Field(min_length=1)
    set: dict[str, Any] = Field(default_factory=dict)

    @field_validator("set")
    @classmethod
    def _paths(cls, fields: dict[str, Any]) -> dict[str, Any]:
        for path in fields:
            if not re.match(PATH_PATTERN, path):
                raise ValueError(f"{path!r} is not a dotted path (e.g. faults, link.latency_s)")
        return fields


@dataclass(frozen=True, slots=True)
class Kept:
    """What a campaign's runs keep besides metrics.json, trajectory.csv, warnings.csv and
    the effective scenario: the recorder's MCAP (`recording`) and the run's figure.png."""

    recording: bool = True
    figure: bool = True


class Campaign(_Strict):
    """One campaign file (docs/campaigns.md)."""

    name: str = Field(pattern=r"^[a-z0-9][a-z0-9-]*$")
    description: str = ""
    scenarios: list[str] = Field(min_length=1)
    warners: list[str] = Field(default_factory=lambda: ["rlrws"], min_length=1)
    drivers: list[str | None] = Field(
        default_factory=lambda: [None],
        description="simulated drivers (hil.sim.drivers); none given: each scenario's own",
    )
    mode: Literal["lockstep", "realtime"] = "lockstep"
    design: Design = Design()
    cases: list[Case] = Field(
        default_factory=list, description="named scenario settings, each run with every point"
    )
    factors: dict[str, Factor] = Field(default_factory=dict)
    search: Search | None = None
    keep_recording: bool = Field(True, description="false: no recorder process, no MCAP")
    keep_figures: bool = Field(
        True, description="false: no figure.png per run (the report draws its worst runs')"
    )
    report_axes: list[str] = Field(
        default_factory=list,
        max_length=2,
        description="the two factors of the report's heatmaps (default: the first two that vary)",
    )

    @property
    def _design_points(self) -> int:
        """How many assignments the design makes (a random design's repeats counted)."""
        if self.design.kind != "grid":
            return self.design.count or 0
        return math.prod(
            f.count if isinstance(f, Range) else len(f)  # type: ignore[arg-type]
            for f in self.factors.values()
        )

    @property
    def points(self) -> int:
        """The design's points for every scenario, warner, driver and case, before
        duplicates are dropped (`hil.campaign.points.plan_points`)."""
        runs = len(self.scenarios) * len(self.warners) * len(self.drivers)
        return runs * max(1, len(self.cases)) * self._design_points

    @property
    def kept(self) -> Kept:
        """What each of its runs keeps besides the files every run keeps."""
        return Kept(recording=self.keep_recording, figure=self.keep_figures)

    @field_validator("design", mode="before")
    @classmethod
    def _design_name(cls, value: object) -> object:
        return {"kind": value} if isinstance(value, str) else value

    @field_validator("warners")
    @classmethod
    def _warners(cls, names: list[str]) -> list[str]:
        return [check_warner(name) for name in names]

    @field_validator("drivers", mode="before")
    @classmethod
    def _drivers(cls, names: object) -> object:
        if isinstance(names, list):
            for name in names:
                check_driver(name)
            return names or [None]
        return names

    @field_validator("factors", mode="before")
    @classmethod
    def _factors(cls, factors: object) -> object:
        """Each factor as the one form its value has, so an error names that form's keys."""
        if not isinstance(factors, dict):
            return factors
        out: dict[str, Factor] = {}
        for path, value in factors.items():
            if not isinstance(path, str) or not re.match(PATH_PATTERN, path):
                raise ValueError(
                    f"{path!r} is not a dotted path (e.g. link.latency_s, faults[0].kind)"
                )
            if isinstance(value, dict):
                form: type[BaseModel] = Distribution if "distribution" in value else Range
            elif isinstance(value, list):
                form = _Values
            else:
                raise ValueError(
                    f"factor {path!r}: a list of values, a range {{start, stop, step}} or a "
                    "distribution {distribution, ...}, not a single value"
                )
            try:
                parsed = form.model_validate({"values": value} if form is _Values else value)
            except ValidationError as err:
                raise ValueError(f"factor {path!r}: {validation_message(err, value)}") from None
            out[path] = parsed.values if isinstance(parsed, _Values) else parsed  # type: ignore[assignment]
        return out

    @model_validator(mode="after")
    def _consistent(self) -> Campaign:
        if self.design.kind == "grid":
            for path, factor in self.factors.items():
                if isinstance(factor, Distribution):
                    raise ValueError(
                        f"factor {path!r} is a distribution: a grid needs a list or a range"
                    )
        for axis in self.report_axes:
            if axis not in self.factors and not (axis == "case" and self.cases):
                raise ValueError(f"report_axes: {axis!r} is not a factor")
        names = [c.name for c in self.cases]
        for name in names:
            if names.count(name) > 1:
                raise ValueError(f"cases: the name {name!r} is given twice")
        if "case" in self.factors:
            raise ValueError("'case' is the cases' column, not a factor")
        if self.points > MAX_POINTS:
            raise ValueError(
                f"{self.points:,} points (scenarios x warners x drivers x cases x the design's "
                f"{self._design_points:,}): a campaign plans at most {MAX_POINTS:,}"
            )
        if self.search is not None:
            if self.cases:
                raise ValueError("a campaign with cases takes no [search]")
            for path in self.search.per:
                if path not in self.factors:
                    raise ValueError(f"search.per: {path!r} is not a factor")
            if self.search.factor in self.search.per:
                raise ValueError("search.per cannot hold the searched factor")
        return self


def campaign_from_dict(data: dict[str, object], source: str) -> Campaign:
    """Validate a parsed campaign file; `source` names it in errors."""
    try:
        return Campaign.model_validate(data)
    except ValidationError as err:
        message = validation_message(err, data, Campaign)
        raise CampaignError(f"invalid campaign {source}: {message}") from None


def builtin_campaigns() -> list[str]:
    """The names of the campaigns in hil/campaign/builtin/."""
    return sorted(p.stem for p in BUILTIN_DIR.glob("*.toml"))


def campaign_path(name_or_path: str | Path) -> Path:
    """A built-in campaign's file by name, or the given file."""
    text = str(name_or_path)
    if text in builtin_campaigns():
        return BUILTIN_DIR / f"{text}.toml"
    path = Path(text)
    if not path.is_file():
        known = builtin_campaigns()
        raise CampaignError(
            f"campaign file not found: {path}{did_you_mean(text, known)} "
            f"(built-in: {', '.join(known)})"
        )
    return path


def load_campaign(name_or_path: str | Path) -> tuple[Campaign, Path]:
    """A campaign and its file; scenario paths in it are relative to that file."""
    path = campaign_path(name_or_path)
    try:
        data = loads_toml(path.read_text(encoding="utf-8"))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as err:
        raise CampaignError(f"campaign file {path} is not valid TOML: {err}") from None
    return campaign_from_dict(data, str(path)), path


def scenario_ref(name: str, campaign_file: Path) -> str:
    """A scenario named in a campaign: a built-in name, or a path relative to the file."""
    if name in BUILTIN_SCENARIOS:
        return name
    path = Path(name)
    return str(path if path.is_absolute() else campaign_file.parent / path)
