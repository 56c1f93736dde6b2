"""The simulated drivers' table: each driver's name and the model of its `[driver.params]`.

`DRIVERS` is the one list of drivers: a scenario's `driver.name`, `--driver`'s choices (the
CLI's, a campaign's `drivers`) and the params a scenario may give are read from it. The params
belong to the scenario file's schema, so the loader validates them with the rest of the file.
Each entry's behaviour is one class in `hil.sim.drivers`, registered against its name there
(`@registered`; the scenarios room is below the simulation's, so the table names no class):
adding a driver is one entry here and one class there. `unaided` gives a driver without a
display (the attentive `human`, for a paired run with no warner).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, Literal

from pydantic import ConfigDict, Field, ValidationError, model_validator

from rlrws.common.input_errors import did_you_mean, validation_message
from rlrws.common.settings_file import StrictNumbers


class _Params(StrictNumbers):
    model_config = ConfigDict(frozen=True, extra="forbid")


class ResponseParams(_Params):
    """How a driver who follows the warning acts on it."""

    baseline_decel_mps2: float = Field(
        3.0, gt=0, description="fixed comfortable deceleration for a step warning (baseline)"
    )
    stop_margin_m: float = Field(1.0, ge=0, description="where a step-warning stop aims, before 0")


class IgnoreUntilParams(ResponseParams):
    distance_m: float | None = Field(None, gt=0, description="start following this close")
    on_red: bool = Field(True, description="start following at the first red warning")

    @model_validator(mode="after")
    def _trigger(self) -> IgnoreUntilParams:
        if self.distance_m is None and not self.on_red:
            raise ValueError("ignore-until needs distance_m or on_red = true, or it never acts")
        return self


class ReactionDelayParams(ResponseParams):
    delay_s: float = Field(1.0, ge=0, description="the driver acts on the warning this late")


class PartialParams(ResponseParams):
    fraction: float = Field(0.5, ge=0, le=1, description="share of the response applied")


class _NoParams(_Params):
    pass


Reliance = Literal["attentive", "complacent", "blind"]
"""How much a human driver leaves to the display (`hil.sim.drivers.Human`):

- `attentive`: looks at the light as well as at the display; never runs a red it can see and
  stop for, and follows no advice (a green, an acceleration) into a red it sees.
- `complacent`: follows the display; looks up and drives by the light only `takeover_s` after
  the display stops advising (it shows no advice, or nothing at all).
- `blind`: never looks at the light: `compliant`, the worst case of a driver who trusts the
  display."""

ITE_REACTION_S = 1.0
"""The ITE's perception-reaction time to a signal change (ITE, "Guidelines for Determining
Traffic Signal Change and Clearance Intervals", 2020: 1.0 s)."""
ITE_COMFORT_DECEL_MPS2 = 3.0
"""The ITE's comfortable deceleration for a stop at a signal (10 ft/s^2, about 3.0 m/s^2)."""
SIGHT_DISTANCE_M = 190.0
"""How far before its stop line a driver sees the signal head: MUTCD 2009 Table 4D-2's minimum
sight distance to a signal face at 55 mph (625 ft, 190 m), the paper's 24.6 m/s."""
TAKEOVER_S = 3.0
"""How long a complacent driver takes to look up once the display stops advising: about the
mean take-over time of the automated-driving literature (Eriksson and Stanton 2017, 2.7 s)."""


class HumanParams(ResponseParams):
    """A driver with eyes of its own beside the display (`hil.sim.drivers.Human`). While
    it looks at the light, SUMO's Krauss and junction model drives it with these parameters;
    while the display advises, the display drives (as `compliant`, by `ResponseParams`)."""

    reliance: Reliance = Field("attentive", description="attentive | complacent | blind")
    reaction_s: float = Field(
        ITE_REACTION_S,
        ge=0.1,
        le=5.0,
        description="perception-reaction time: SUMO's action step while SUMO drives (ITE 1.0 s)",
    )
    comfort_decel_mps2: float = Field(
        ITE_COMFORT_DECEL_MPS2,
        gt=0,
        description="SUMO's decel for this driver: its yellow decision (stop if it can at "
        "this rate, else go) and its stops (ITE 3.0 m/s^2)",
    )
    emergency_decel_mps2: float | None = Field(
        None,
        gt=0,
        description="SUMO's emergencyDecel for this driver (for a red it sees late); none: "
        "the ego vehicle's own (`ego.krauss.emergency_decel_mps2`)",
    )
    sight_distance_m: float = Field(
        SIGHT_DISTANCE_M,
        gt=0,
        description="the driver sees the light from this far before its stop line (MUTCD "
        "Table 4D-2 at 55 mph: 190 m)",
    )
    takeover_s: float = Field(
        TAKEOVER_S,
        ge=0,
        description="complacent: looks up this long after the display stops advising",
    )

    @model_validator(mode="after")
    def _human(self) -> HumanParams:
        steps = self.reaction_s / 0.1
        if abs(steps - round(steps)) > 1e-6:
            raise ValueError(
                f"reaction_s must be a multiple of the 0.1 s step (SUMO's action step), "
                f"got {self.reaction_s}"
            )
        if self.emergency_decel_mps2 is not None and (
            self.emergency_decel_mps2 < self.comfort_decel_mps2
        ):
            raise ValueError("emergency_decel_mps2 must be >= comfort_decel_mps2")
        return self


DRIVERS: dict[str, type[_Params]] = {
    "compliant": ResponseParams,
    "human": HumanParams,
    "ignore-until": IgnoreUntilParams,
    "reaction-delay": ReactionDelayParams,
    "partial": PartialParams,
    "sumo-default": _NoParams,
    "red-runner": _NoParams,
}
"""Every simulated driver by name, with the model of its params (its class: `hil.sim.drivers`)."""

DEFAULT_DRIVER = "compliant"
"""A scenario's driver when it names none."""


def driver_names() -> tuple[str, ...]:
    """The drivers' names, sorted: what `--driver` and a scenario's `driver.name` may say."""
    return tuple(sorted(DRIVERS))


def check_driver(name: str) -> str:
    """`name` if it is a driver of the table; ValueError naming the known ones otherwise."""
    if name not in DRIVERS:
        hint = did_you_mean(name, DRIVERS)
        raise ValueError(f"unknown driver {name!r}{hint} (known: {', '.join(driver_names())})")
    return name


def validate_driver_params(name: str, params: Mapping[str, Any]) -> _Params:
    """Validate a driver's params; ValueError naming the driver and the bad key."""
    try:
        return DRIVERS[check_driver(name)].model_validate(dict(params))
    except ValidationError as err:
        message = validation_message(err, dict(params), DRIVERS[name])
        raise ValueError(f"driver {name!r}: {message}") from None


UNAIDED_DRIVER = "human"
_HUMAN_KEYS = frozenset(HumanParams.model_fields) - frozenset(ResponseParams.model_fields)
_WITHOUT_DISPLAY = frozenset({"sumo-default", "red-runner"})
"""Drivers that never act on the display: without one they drive as they do with it."""


def unaided(name: str, params: Mapping[str, Any]) -> tuple[str, dict[str, Any]]:
    """This driver without a display, as (name, params): the paired run of the same scenario
    with no warner, the driver driving by the light alone. A driver of the display (`human`
    of any reliance, `compliant`, `ignore-until`, ...) becomes the attentive `human` with the
    same human params it gives (reaction time, sight distance, decelerations; the defaults
    otherwise): a complacent or blind driver whose display is off looks at the light. A driver
    that never acts on the display (`sumo-default`, `red-runner`) is itself."""
    check_driver(name)
    if name in _WITHOUT_DISPLAY:
        return name, dict(params)
    kept = {k: v for k, v in params.items() if k in _HUMAN_KEYS - {"reliance", "takeover_s"}}
    return UNAIDED_DRIVER, {**kept, "reliance": "attentive"}
