"""Settings of `rsu-sim`, read from its `--config FILE` (TOML)."""

from __future__ import annotations

from pydantic import ConfigDict, Field, field_validator, model_validator

from rlrws.bus import LinkSettings, NodeSettings, keys
from rlrws.bus.link import DEFAULT_LATENCY_S
from rlrws.common.settings_file import SettingsPath, StrictNumbers
from rlrws.common.udp import parse_udp_address
from rlrws.dot2.settings import SigningSettings
from rlrws.messages.faults import KINDS, RSU, FaultSpec


class RsuSettings(StrictNumbers):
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
    air: LinkSettings = LinkSettings(latency_s=DEFAULT_LATENCY_S)
    truth_key: str = Field(
        keys.TRUTH_SIGNAL,
        description="key of its controller's truth (another intersection's: truth/signal/<name>)",
    )

    signing: SigningSettings | None = Field(
        None, description="sign SPaT and MAP (IEEE 1609.2, PSID 0x82); none: send them bare"
    )

    faults: tuple[FaultSpec, ...] = Field(
        (), description="the RSU's faults (rsu_sim.faults), applied to its SPaT and MAP"
    )

    udp_forward: str | None = Field(
        None,
        description="also send every SPaT and MAP frame as a UDP datagram to HOST:PORT (a "
        "real OBU's or a warner's on another machine; realtime)",
    )

    @field_validator("truth_key")
    @classmethod
    def _key(cls, key: str) -> str:
        return keys.check_suffix(key)

    @field_validator("faults")
    @classmethod
    def _rsu_kinds(cls, faults: tuple[FaultSpec, ...]) -> tuple[FaultSpec, ...]:
        return KINDS.validate(faults, at=(RSU,))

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
