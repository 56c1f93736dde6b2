"""Schema of the signal controller truth the rig publishes on `P/truth/signal`.

The RSU parses every sample with these models so a malformed truth is rejected with a
message naming the bad field (and counted by the process), never half-used.
Times are absolute clock seconds (the rig's simulated time), like every time on the bus.
"""

from __future__ import annotations

from enum import StrEnum

from pydantic import BaseModel, ConfigDict, Field, model_validator


class SignalState(StrEnum):
    """State of one signal group as the controller drives it."""

    RED = "red"
    YELLOW = "yellow"
    GREEN = "green"
    OFF = "off"


class _Truth(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False)


class GroupTruth(_Truth):
    """One signal group now: its state and when that state ends (None if not known)."""

    signal_group: int = Field(ge=1, le=255)
    state: SignalState
    min_end_s: float | None = None
    max_end_s: float | None = None
    likely_end_s: float | None = None

    @model_validator(mode="after")
    def _ordered(self) -> GroupTruth:
        if (
            self.min_end_s is not None
            and self.max_end_s is not None
            and self.min_end_s > self.max_end_s
        ):
            raise ValueError(f"min_end_s {self.min_end_s} is after max_end_s {self.max_end_s}")
        return self


class LatLon(_Truth):
    lat_deg: float = Field(ge=-90, le=90)
    lon_deg: float = Field(ge=-180, le=180)


class IngressLane(_Truth):
    """An approach lane as a polyline from upstream to its stop bar (last point)."""

    lane_id: int = Field(ge=0, le=255)
    signal_group: int = Field(ge=1, le=255)
    width_m: float = Field(3.2, gt=0)
    points: tuple[LatLon, ...] = Field(min_length=2)


class WorldGeometry(_Truth):
    """The rig's intersection: reference point and the ingress lanes the MAP describes."""

    intersection_id: int = Field(ge=0, le=65535)
    ref: LatLon
    lanes: tuple[IngressLane, ...] = Field(min_length=1)


class SignalTruth(_Truth):
    """One `P/truth/signal` sample."""

    t_s: float
    intersection_id: int = Field(ge=0, le=65535)
    groups: tuple[GroupTruth, ...]
    geometry: WorldGeometry | None = None
