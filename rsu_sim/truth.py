"""Schemas of what the RSU reads: the signal truth on `P/truth/signal` and the intersection
geometry file (`python -m hil.world geometry` output, `hil.world.geometry.WorldGeometry`).

Every sample is parsed with these models, so a malformed truth is rejected with a message
naming the bad field (and counted by the process), never half-used. Fields the RSU does not
use are ignored, so the rig may add more. Times are absolute clock seconds.
"""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict, Field, model_validator

from rlrws.common.types import Phase


class _Truth(BaseModel):
    model_config = ConfigDict(frozen=True, extra="ignore", allow_inf_nan=False)


class PhaseInterval(_Truth):
    """An upcoming phase of a signal group in the controller's plan."""

    state: Phase
    start_s: float
    end_s: float


class GroupTruth(_Truth):
    """One signal group now: its state, when that state ends, and the plan after it."""

    state: Phase
    min_end_s: float
    max_end_s: float
    likely_end_s: float
    next: tuple[PhaseInterval, ...] = ()

    @model_validator(mode="after")
    def _ordered(self) -> GroupTruth:
        if not self.min_end_s <= self.likely_end_s <= self.max_end_s:
            raise ValueError(
                f"end times out of order: min {self.min_end_s}, likely {self.likely_end_s},"
                f" max {self.max_end_s}"
            )
        return self


class SignalTruth(_Truth):
    """One `P/truth/signal` sample; `signal_groups` is keyed by the group number."""

    t_s: float
    signal_groups: dict[int, GroupTruth] = Field(min_length=1)


LatLon = tuple[float, float]


class LaneLinkGeometry(_Truth):
    egress_map_lane_id: int = Field(ge=0, le=255)
    signal_group: int = Field(ge=1, le=255)


class IngressLaneGeometry(_Truth):
    """An approach lane; `nodes_latlon[0]` is the stop bar centre, then upstream."""

    map_lane_id: int = Field(ge=0, le=255)
    approach_id: int = Field(ge=0, le=15)
    width_m: float = Field(gt=0)
    nodes_latlon: tuple[LatLon, ...] = Field(min_length=2)
    links: tuple[LaneLinkGeometry, ...]


class EgressLaneGeometry(_Truth):
    """A lane leaving the junction; `nodes_latlon[0]` is at the junction edge."""

    map_lane_id: int = Field(ge=0, le=255)
    approach_id: int = Field(ge=0, le=15)
    width_m: float = Field(gt=0)
    nodes_latlon: tuple[LatLon, ...] = Field(min_length=2)


class WorldGeometry(_Truth):
    """The rig's intersection as the MAP describes it."""

    intersection_id: int = Field(ge=0, le=65535)
    ref_lat_deg: float = Field(ge=-90, le=90)
    ref_lon_deg: float = Field(ge=-180, le=180)
    ingress: tuple[IngressLaneGeometry, ...] = Field(min_length=1)
    egress: tuple[EgressLaneGeometry, ...] = ()
