"""The settings of the warner core, apart from the core itself.

Kept out of `rlrws.core.warner` so that the warner process can read and validate its settings
without importing the traffic prediction's filter stack (filterpy, scipy.stats, numba: 0.7 s
of CPU at start-up); `rlrws.app.warmup` loads the core in the background.
"""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict, Field, field_validator

from rlrws.common.params import PAPER_TRAFFIC, BaselineSettings, ColorBands, TrafficParams
from rlrws.core.registry import warner_names
from rlrws.mpc.settings import MpcSettings
from rlrws.prediction.settings import PredictorSettings


class WarnerSettings(BaseModel):
    """Everything the core is configured with; validated once at the edge."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    algorithm: str = Field(
        "rlrws", description="the registered warner to run (entry-point group rlrws.warners)"
    )
    mpc: MpcSettings = MpcSettings()
    baseline: BaselineSettings = BaselineSettings()
    traffic: TrafficParams = PAPER_TRAFFIC
    predictor: PredictorSettings = PredictorSettings()
    colors: ColorBands = ColorBands()
    connected_max_age_s: float = Field(
        1.0, gt=0, description="connected vehicles not seen for longer are dropped"
    )
    prediction_max_age_s: float = Field(
        1.0, gt=0, description="an older prediction is not used; the MPC assumes constant speed"
    )

    @field_validator("algorithm")
    @classmethod
    def _registered(cls, name: str) -> str:
        if name not in warner_names():
            raise ValueError(f"unknown warner {name!r}; registered: {', '.join(warner_names())}")
        return name
