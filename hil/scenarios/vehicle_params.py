"""What every vehicle table of a scenario shares: the strict base model, the legs and the
Krauss parameters (`[ego]`, `[[vehicles]]` and `[[flows]]` all take them)."""

from __future__ import annotations

from typing import Literal

from pydantic import ConfigDict, Field, model_validator

from rlrws.common.settings_file import StrictNumbers

LegName = Literal["south", "east", "north", "west"]
LaneIndex = Literal[0, 1]
"""0 the right lane, 1 the left (two through lanes a direction)."""


class StrictModel(StrictNumbers):
    """Frozen, unknown keys refused, every number finite: the base of every scenario table."""

    model_config = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False)


class KraussParams(StrictModel):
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
