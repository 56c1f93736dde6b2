"""Simulated drivers: how the ego reacts to the warning on its display.

A driver is pure: the time, the ego's truth and the latest warning in, an acceleration out
(None: the driver is not acting on the warning and SUMO's Krauss model drives, which with the
rig's speed mode runs red lights). The reaction to a warning depends on the warner:

- rlrws: the paper's driver model a = -u / 20 (Section 3.2.2); positive u brakes.
- baseline (a single-stage warning): once warned, brake at a fixed comfortable deceleration,
  starting when that deceleration stops the car just before the bar (harder if warned too late
  for it); until then keep driving.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, Protocol

from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from rlrws.common.params import ColorBands
from rlrws.common.types import WarningOutput, WarningStatus
from rlrws.messages.truth import VehicleTruth
from rlrws.messages.warning import WarningMessage

PAPER_GAIN = 20.0
"""a = -u / PAPER_GAIN: the paper's linear driver model."""

_NO_ADVICE = {WarningStatus.NO_SPAT, WarningStatus.PASSED, WarningStatus.INVALID_INPUT}
_RED_ABOVE = ColorBands().red_above


@dataclass(frozen=True, slots=True)
class DriverWarning:
    """What the driver sees of a warning: its value u, colour, advice, status, who made it."""

    t_s: float
    value: float
    color: str
    advised_accel_mps2: float
    status: WarningStatus
    algorithm: str

    @classmethod
    def from_output(cls, w: WarningOutput) -> DriverWarning:
        return cls(w.t_s, w.value, w.color, w.advised_accel_mps2, w.status, w.algorithm)

    @classmethod
    def from_message(cls, m: WarningMessage) -> DriverWarning:
        return cls(m.t_s, m.value, m.color, m.advised_accel_mps2, m.status, m.algorithm)

    @classmethod
    def from_json(cls, d: Mapping[str, Any]) -> DriverWarning:
        """From the decoded `P/warner/warning` payload; ValueError naming the bad field."""
        return cls.from_message(WarningMessage.model_validate(d))

    @property
    def is_red(self) -> bool:
        return self.value > _RED_ABOVE


class Driver(Protocol):
    """`obeys_signals`: True only for a driver SUMO drives with its default (light-obeying)
    speed mode; every other ego may run red lights."""

    obeys_signals: bool

    def accel(
        self, now_s: float, ego: VehicleTruth, warning: DriverWarning | None
    ) -> float | None: ...


class _Params(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid")


class ResponseParams(_Params):
    """How a driver who follows the warning acts on it."""

    baseline_decel_mps2: float = Field(
        3.0, gt=0, description="fixed comfortable deceleration for a baseline (step) warning"
    )
    stop_margin_m: float = Field(1.0, ge=0, description="where a baseline stop aims, before 0")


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


PARAMS: dict[str, type[_Params]] = {
    "compliant": ResponseParams,
    "ignore-until": IgnoreUntilParams,
    "reaction-delay": ReactionDelayParams,
    "partial": PartialParams,
    "sumo-default": _NoParams,
    "red-runner": _NoParams,
}


def validate_driver_params(name: str, params: Mapping[str, Any]) -> _Params:
    """Validate a driver's params; ValueError naming the driver and the bad key."""
    if name not in PARAMS:
        raise ValueError(f"unknown driver {name!r}; known: {', '.join(PARAMS)}")
    try:
        return PARAMS[name].model_validate(dict(params))
    except ValidationError as err:
        bad = "; ".join(f"{'.'.join(map(str, e['loc']))}: {e['msg']}" for e in err.errors())
        raise ValueError(f"driver {name!r}: {bad}") from None


class Response:
    """How a following driver turns a warning into an acceleration (None: no advice).

    To the rlrws warning: a = -u / 20. To the baseline's step warning: keep driving until a
    stop at `baseline_decel_mps2` would end `stop_margin_m` before the bar, then brake at that
    rate (or harder, if re-aiming at that point needs more) until stopped or the warning
    ends; a warning too late for the comfortable rate gets the harder one needed.
    """

    def __init__(self, params: ResponseParams, baseline: bool) -> None:
        self.params = params
        self.baseline = baseline
        self._stopping = False

    def __call__(self, ego: VehicleTruth, w: DriverWarning | None) -> float | None:
        if w is None or w.status in _NO_ADVICE:
            self._stopping = False
            return None
        if not self.baseline:
            return -w.value / PAPER_GAIN
        if w.value <= 0 or ego.x_m is None or ego.x_m >= 0:
            self._stopping = False  # not warned, or nothing left to stop for
            return None
        v = ego.speed_mps
        if v <= 0.0:
            return 0.0  # stopped and still warned: stay
        room_m = max(-ego.x_m - self.params.stop_margin_m, 0.1)
        needed = v * v / (2.0 * room_m)
        self._stopping = self._stopping or needed >= self.params.baseline_decel_mps2
        return -max(needed, self.params.baseline_decel_mps2) if self._stopping else None


class Compliant:
    """Follows every warning exactly."""

    obeys_signals = False

    def __init__(self, params: ResponseParams, baseline: bool) -> None:
        self.respond = Response(params, baseline)

    def accel(self, now_s: float, ego: VehicleTruth, warning: DriverWarning | None) -> float | None:
        return self.respond(ego, warning)


class IgnoreUntil:
    """Ignores the warning until the ego is `distance_m` from the bar or sees a red warning;
    from then on (latched) follows it exactly."""

    obeys_signals = False

    def __init__(self, params: IgnoreUntilParams, baseline: bool) -> None:
        self.params = params
        self.respond = Response(params, baseline)
        self.triggered_s: float | None = None

    def accel(self, now_s: float, ego: VehicleTruth, warning: DriverWarning | None) -> float | None:
        if self.triggered_s is None:
            near = (
                self.params.distance_m is not None
                and ego.x_m is not None
                and -self.params.distance_m <= ego.x_m
            )
            red = self.params.on_red and warning is not None and warning.is_red
            if not (near or red):
                return None
            self.triggered_s = now_s
        return self.respond(ego, warning)


class ReactionDelay:
    """Acts on the warning that was showing `delay_s` ago."""

    obeys_signals = False

    def __init__(self, params: ReactionDelayParams, baseline: bool) -> None:
        self.params = params
        self.respond = Response(params, baseline)
        self._seen: deque[tuple[float, DriverWarning | None]] = deque()

    def accel(self, now_s: float, ego: VehicleTruth, warning: DriverWarning | None) -> float | None:
        self._seen.append((now_s, warning))
        cutoff_s = now_s - self.params.delay_s + 1e-9
        while len(self._seen) > 1 and self._seen[1][0] <= cutoff_s:
            self._seen.popleft()  # the head is now the last warning shown by the cutoff
        t_s, delayed = self._seen[0]
        return self.respond(ego, delayed if t_s <= cutoff_s else None)


class Partial:
    """Applies a fixed fraction of the response."""

    obeys_signals = False

    def __init__(self, params: PartialParams, baseline: bool) -> None:
        self.params = params
        self.respond = Response(params, baseline)

    def accel(self, now_s: float, ego: VehicleTruth, warning: DriverWarning | None) -> float | None:
        a = self.respond(ego, warning)
        return None if a is None else self.params.fraction * a


class SumoDefault:
    """Plain Krauss obeying the light: the paper's comparison. Never acts on the warning."""

    obeys_signals = True

    def accel(self, now_s: float, ego: VehicleTruth, warning: DriverWarning | None) -> None:
        return None


class RedRunner:
    """Never acts on the warning and, with the rig's speed mode, drives through the red."""

    obeys_signals = False

    def accel(self, now_s: float, ego: VehicleTruth, warning: DriverWarning | None) -> None:
        return None


def make_driver(name: str, params: Mapping[str, Any], warner: str) -> Driver:
    """Build a driver by scenario name. `warner` ("rlrws", "baseline", "none") picks the
    reaction: a = -u/20 to the rlrws warning, a timed fixed-deceleration stop to the baseline."""
    if warner not in ("rlrws", "baseline", "none"):
        raise ValueError(f"unknown warner {warner!r}; known: rlrws, baseline, none")
    p = validate_driver_params(name, params)
    baseline = warner == "baseline"
    if isinstance(p, IgnoreUntilParams):
        return IgnoreUntil(p, baseline)
    if isinstance(p, ReactionDelayParams):
        return ReactionDelay(p, baseline)
    if isinstance(p, PartialParams):
        return Partial(p, baseline)
    if isinstance(p, ResponseParams):
        return Compliant(p, baseline)
    if name == "sumo-default":
        return SumoDefault()
    return RedRunner()
