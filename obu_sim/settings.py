"""Settings of `obu-sim`, read from its `--config FILE` (TOML)."""

from __future__ import annotations

from pydantic import ConfigDict, Field, field_validator, model_validator

from rlrws.bus import LinkSettings, NodeSettings
from rlrws.common.settings_file import SettingsPath, StrictNumbers
from rlrws.dot2.settings import SigningSettings
from rlrws.messages.faults import KINDS, OBU, FaultSpec

NO_DELAY = LinkSettings(latency_s=0.0)


class ObuSettings(StrictNumbers):
    """One on-board unit and its vehicle network: which vehicle, what it emits, how often.

    The RSU's position comes from the intersection geometry file (its reference point) unless
    `rsu_lat_deg`/`rsu_lon_deg` are given.
    """

    model_config = ConfigDict(frozen=True, extra="forbid")

    node: NodeSettings
    ego_id: str = Field("ego", min_length=1, description="the vehicle this OBU rides in")
    geometry_file: SettingsPath | None = Field(
        None, description="`python -m hil.world geometry` JSON (relative: to this file)"
    )
    rsu_lat_deg: float | None = Field(None, ge=-90, le=90)
    rsu_lon_deg: float | None = Field(None, ge=-180, le=180)
    v2x_range_m: float = Field(500.0, gt=0, description="V2X relayed only this close to the RSU")
    v2v_range_m: float = Field(
        500.0, gt=0, description="connected vehicles' BSMs heard only this close to the ego"
    )
    radar_enabled: bool = True
    radar_range_m: float = Field(150.0, gt=0, description="lead reported only this close")
    gnss_sigma_m: float = Field(0.1, ge=0, description="horizontal GNSS noise per axis")
    seed: int = Field(0, description="GNSS noise seed")
    gnss_period_s: float = Field(0.1, gt=0, description="ego BSM (GNSS fix) period")
    bsm_period_s: float = Field(0.1, gt=0, description="connected vehicles' BSM period")
    can_period_s: float = Field(0.02, gt=0, description="VEHICLE_DYNAMICS period (50 Hz)")
    radar_period_s: float = Field(0.05, gt=0, description="RADAR_LEAD period (20 Hz)")
    truth_max_age_s: float = Field(0.5, gt=0, description="emit nothing from older truth")
    can_channel: str = "vehicle"
    gnss: LinkSettings = NO_DELAY
    v2x: LinkSettings = NO_DELAY
    can: LinkSettings = NO_DELAY
    signing: SigningSettings | None = Field(
        None,
        description="sign the connected vehicles' BSMs (IEEE 1609.2, PSID 0x20); none: bare",
    )
    faults: tuple[FaultSpec, ...] = Field(
        (), description="the OBU's faults (obu_sim.faults), applied before it emits or relays"
    )

    @field_validator("faults")
    @classmethod
    def _obu_kinds(cls, faults: tuple[FaultSpec, ...]) -> tuple[FaultSpec, ...]:
        return KINDS.validate(faults, at=(OBU,))

    @model_validator(mode="after")
    def _rsu_position(self) -> ObuSettings:
        explicit = (self.rsu_lat_deg, self.rsu_lon_deg)
        if explicit.count(None) == 1:
            raise ValueError("rsu_lat_deg and rsu_lon_deg go together")
        if None in explicit and self.geometry_file is None:
            raise ValueError("give geometry_file, or both rsu_lat_deg and rsu_lon_deg")
        return self
