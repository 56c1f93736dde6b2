"""The proposed warner's settings: its `[warner]` table (`algorithm = "rlrws"`).

Kept out of `rlrws.proposed.warner` so that the warner process can read and validate its
settings without importing the traffic prediction's filter stack (filterpy, scipy.stats:
about half a second of CPU at start-up); `rlrws.app.warmup` loads the core in the background.
"""

from __future__ import annotations

from pydantic import Field

from rlrws.common.params import PAPER_TRAFFIC, TrafficParams
from rlrws.core.settings import WarnerSettings
from rlrws.mpc.settings import MpcSettings
from rlrws.prediction.settings import PredictorSettings

NAME = "rlrws"
"""The proposed warner's registered name."""


class ProposedSettings(WarnerSettings):
    """The shared keys, the MPC's, the traffic model's and the filter's, and the ages beyond
    which the prediction's inputs and the prediction itself are not used."""

    algorithm: str = Field(
        NAME, description="the registered warner to run (entry-point group rlrws.warners)"
    )
    mpc: MpcSettings = MpcSettings()
    traffic: TrafficParams = PAPER_TRAFFIC
    predictor: PredictorSettings = PredictorSettings()
    connected_max_age_s: float = Field(
        1.0, gt=0, description="connected vehicles not seen for longer are dropped"
    )
    prediction_max_age_s: float = Field(
        1.0, gt=0, description="an older prediction is not used; the MPC assumes constant speed"
    )
