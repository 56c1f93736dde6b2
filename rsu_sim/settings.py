"""Settings of `rsu-sim`, read from its `--config FILE` (TOML)."""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

from rlrws.bus import LinkSettings, NodeSettings
from rlrws.bus.config import SettingsPath
from rlrws.common.udp import parse_udp_address


class RsuSettings(BaseModel):
    """One roadside unit: where its geometry comes from, its rates and its air link."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    node: NodeSettings
    geometry_file: SettingsPath = Field(
        description="`python -m hil.world geometry` JSON (relative: to this file)"
    )
    intersection_id: int | None = Field(
        None, ge=0, le=65535, description="IntersectionReferenceID; default: the geometry's"
    )
    spat_period_s: float = Field(0.1, gt=0)
    map_period_s: float = Field(1.0, gt=0)
    max_events: int = Field(3, ge=1, le=16, description="phases per signal group in a SPaT")
    truth_max_age_s: float = Field(
        0.5, gt=0, description="no SPaT from a controller truth older than this"
    )
    air: LinkSettings = LinkSettings(latency_s=0.150)
    udp_forward: str | None = Field(
        None,
        description="also send every SPaT and MAP frame as a UDP datagram to HOST:PORT (a "
        "real OBU's or a warner's on another machine; realtime)",
    )

    @field_validator("udp_forward")
    @classmethod
    def _udp(cls, value: str | None) -> str | None:
        if value is not None:
            parse_udp_address(value)
        return value

    @model_validator(mode="after")
    def _udp_on_the_wall_clock(self) -> RsuSettings:
        if self.udp_forward is not None and self.node.time_mode == "lockstep":
            raise ValueError("udp_forward sends on the wall clock: node.time_mode = 'realtime'")
        return self
