"""Settings of `rlrws-warner`, read from its `--config FILE` (TOML).

This file is the only thing that differs between the warner in the rig and in a vehicle:
bus endpoints, clock source, algorithm, staleness limits, input bounds, plausibility, the SPaT
conflict monitor and the V2X security (trust anchors, whether signatures are required). The
`[warner]` table is the core's: validated by the settings model of the warner its `algorithm`
names (`rlrws.core.registry.warner_settings`).
"""

from __future__ import annotations

import ipaddress
from collections.abc import Mapping
from typing import Any

from pydantic import (
    ConfigDict,
    Field,
    SerializeAsAny,
    ValidationInfo,
    field_validator,
    model_validator,
)

from rlrws.app.canport import CanSettings
from rlrws.app.freshness import StalenessSettings
from rlrws.app.inputs import InputSettings
from rlrws.app.monitor import MonitorSettings
from rlrws.app.plausibility import PlausibilitySettings
from rlrws.app.spat_timing import SpatTimingSettings
from rlrws.app.udpport import V2xUdpSettings
from rlrws.bus import LinkSettings, NodeSettings, keys
from rlrws.common.params import PAPER_MPC, PAPER_TRAFFIC
from rlrws.common.settings_file import StrictNumbers
from rlrws.common.udp import parse_udp_address
from rlrws.core.registry import warner_settings
from rlrws.core.settings import WarnerSettings
from rlrws.dot2.settings import SecuritySettings
from rlrws.j2735.matching import MatcherSettings


class WarnerAppSettings(StrictNumbers):
    """The warner process: its node, its core (algorithm inside), its input limits."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    node: NodeSettings
    warner: SerializeAsAny[WarnerSettings] = Field(
        default_factory=warner_settings,
        description="the core's settings, by the model of the warner `algorithm` names (its "
        "plugin's `settings`); default: the proposed warner's defaults",
    )
    staleness: StalenessSettings = StalenessSettings()
    inputs: InputSettings = InputSettings()
    plausibility: PlausibilitySettings = PlausibilitySettings()
    monitor: MonitorSettings = Field(
        MonitorSettings(),
        description="the SPaT conflict monitor: conflicting greens, end jumps, skipped yellows, "
        "contradictions (a second sender)",
    )
    matcher: MatcherSettings = MatcherSettings()
    spat_timing: SpatTimingSettings = Field(
        SpatTimingSettings(),
        description="how SPaT timing is read: trusted likely times, the arrival lag bound",
    )
    security: SecuritySettings = Field(
        SecuritySettings(), description="IEEE 1609.2 on the V2X input (off: unsigned taken)"
    )
    can: CanSettings = Field(CanSettings(), description="vehicle CAN in, cluster frame out")
    v2x_udp: V2xUdpSettings = Field(
        V2xUdpSettings(), description="V2X also from a real RSU's UDP forward (realtime)"
    )
    allow_unsigned_field_port: bool = Field(
        False,
        description="take unsigned V2X on a v2x_udp.listen address other than loopback: anyone "
        "who reaches that port can then make the warner show green and advise acceleration "
        "at a red (docs/security.md); off, such a config is refused unless "
        "security.require_signatures",
    )
    predict_period_s: float = Field(PAPER_TRAFFIC.update_period_s, gt=0)
    warn_period_s: float = Field(PAPER_MPC.update_period_s, gt=0)
    output: LinkSettings = Field(
        LinkSettings(latency_s=0.0), description="link of the warning key and the cluster frame"
    )
    warning_key: str = Field(
        keys.WARNER_WARNING,
        description="key of the warning samples (a shadow warner's: shadow/<name>/warning)",
    )
    prediction_key: str | None = Field(
        keys.WARNER_PREDICTION,
        description="key of the prediction beside each warning (`rlrws.messages.prediction`: "
        "a core that predicts publishes it); None: none published (a shadow warner)",
    )
    cluster_frame: bool = Field(
        True, description="send RLRWS_WARNING on the vehicle CAN (off: a shadow drives no display)"
    )

    @field_validator("warner", mode="before")
    @classmethod
    def _the_warners_own_model(cls, value: Any, info: ValidationInfo) -> WarnerSettings:
        if not isinstance(value, Mapping | WarnerSettings):
            raise ValueError(f"warner must be a table, got {value!r}")
        return warner_settings(value, context=info.context)

    @field_validator("warning_key", "prediction_key")
    @classmethod
    def _key(cls, key: str | None) -> str | None:
        return None if key is None else keys.check_suffix(key)

    @model_validator(mode="after")
    def _lag_bound_above_the_nominal_lag(self) -> WarnerAppSettings:
        tolerance_s = self.staleness.spat_clock_tolerance_s
        if self.spat_timing.lag_bound_s < tolerance_s:
            raise ValueError(
                f"spat_timing.lag_bound_s {self.spat_timing.lag_bound_s:g} is below "
                f"staleness.spat_clock_tolerance_s {tolerance_s:g} (the nominal lag taken as is)"
            )
        return self

    @model_validator(mode="after")
    def _unsigned_field_port_only_on_loopback(self) -> WarnerAppSettings:
        listen = self.v2x_udp.listen
        if listen is None or self.security.require_signatures or self.allow_unsigned_field_port:
            return self
        if not ipaddress.ip_address(parse_udp_address(listen)[0]).is_loopback:
            raise ValueError(
                f"v2x_udp.listen {listen!r} takes V2X from the network unsigned: anyone who "
                "reaches the port can make the warner show green at a red. Set "
                "security.require_signatures = true (with trust_anchor_files), listen on "
                "loopback (127.0.0.1), or accept the risk with allow_unsigned_field_port = true"
            )
        return self

    @model_validator(mode="after")
    def _real_can_runs_on_the_wall_clock(self) -> WarnerAppSettings:
        if self.can.interface is not None and self.node.time_mode == "lockstep":
            raise ValueError(
                f"can.interface {self.can.interface!r} is a real bus: it needs "
                "node.time_mode = 'realtime' (leave can.interface out to use the bus key)"
            )
        if self.v2x_udp.listen is not None and self.node.time_mode == "lockstep":
            raise ValueError(
                f"v2x_udp.listen {self.v2x_udp.listen!r} is a real RSU's forward: it needs "
                "node.time_mode = 'realtime'"
            )
        return self
