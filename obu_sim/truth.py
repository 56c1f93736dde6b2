"""Schema of the vehicle truth the rig publishes on `P/truth/vehicles` (`hil.sumo_sim.Truth`).

The OBU parses every sample with these models so a malformed truth is rejected with a
message naming the bad field (and counted by the process), never half-used. Fields the OBU
does not use (role, lane position, collisions) are ignored, so the rig may add more.
"""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict, Field


class _Truth(BaseModel):
    model_config = ConfigDict(frozen=True, extra="ignore", allow_inf_nan=False)


class VehicleTruth(_Truth):
    """One vehicle as SUMO has it (position of its front bumper)."""

    id: str = Field(min_length=1)
    connected: bool = False
    lat_deg: float = Field(ge=-90, le=90)
    lon_deg: float = Field(ge=-180, le=180)
    heading_deg: float = Field(ge=0, le=360, description="clockwise from north")
    speed_mps: float = Field(ge=0)
    accel_mps2: float
    length_m: float = Field(gt=0)


class LeadTruth(_Truth):
    """The nearest vehicle ahead of the ego in its lane, bumper to bumper."""

    id: str
    gap_m: float
    speed_mps: float = Field(ge=0)


class VehiclesTruth(_Truth):
    """One `P/truth/vehicles` sample: every vehicle in the world, the ego among them."""

    t_s: float
    ego_id: str
    ego: VehicleTruth | None
    lead: LeadTruth | None
    vehicles: tuple[VehicleTruth, ...]
