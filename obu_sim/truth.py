"""Schema of the vehicle truth the rig publishes on `P/truth/vehicles`.

The OBU parses every sample with these models so a malformed truth is rejected with a
message naming the bad field (and counted by the process), never half-used.
"""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict, Field


class _Truth(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False)


class VehicleTruth(_Truth):
    """One vehicle as SUMO has it; `along_m` is its front's position along `lane`."""

    vehicle_id: str = Field(min_length=1)
    lat_deg: float = Field(ge=-90, le=90)
    lon_deg: float = Field(ge=-180, le=180)
    heading_deg: float = Field(ge=0, lt=360, description="clockwise from north")
    speed_mps: float = Field(ge=0)
    accel_mps2: float
    lane: str
    along_m: float
    length_m: float = Field(5.0, gt=0)
    width_m: float = Field(1.8, gt=0)
    brake_pressed: bool = False
    connected: bool = False


class VehiclesTruth(_Truth):
    """One `P/truth/vehicles` sample: every vehicle in the world, the ego among them."""

    t_s: float
    vehicles: tuple[VehicleTruth, ...]

    def find(self, vehicle_id: str) -> VehicleTruth | None:
        return next((v for v in self.vehicles if v.vehicle_id == vehicle_id), None)
