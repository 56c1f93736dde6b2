"""The filter tuning of the traffic prediction, apart from the filter itself.

Kept out of `predictor` so that a settings file can be read and validated without importing
the filter stack (filterpy, with it scipy.stats: about half a second of CPU), which the
warner process loads in the background (`rlrws.app.warmup`).
"""

from __future__ import annotations

from pydantic import ConfigDict, Field

from rlrws.common.settings_file import StrictNumbers


class PredictorSettings(StrictNumbers):
    """Filter tuning of the traffic prediction (the traffic model is `TrafficParams`).

    Process noise is per model step (0.1 s). Measurement noise covers the sensor and, mostly,
    the gap between one vehicle's speed and the cell-average speed of the model.
    """

    model_config = ConfigDict(frozen=True, extra="forbid")

    sigma_kappa: float = Field(
        0.0, ge=0.0, description="Merwe alpha=1, beta=0 set; kappa >= 0 keeps all weights >= 0"
    )
    process_std_density_veh_per_m: float = Field(0.001, gt=0)
    process_std_speed_mps: float = Field(0.5, gt=0)
    initial_std_density_veh_per_m: float = Field(0.015, gt=0)
    initial_std_speed_mps: float = Field(4.0, gt=0)
    free_flow_density_veh_per_m: float = Field(
        0.015, ge=0.0, description="prior density of unknown cells (<= the critical density)"
    )
    ego_speed_std_mps: float = Field(0.8, gt=0)
    lead_speed_std_mps: float = Field(1.0, gt=0)
    connected_speed_std_mps: float = Field(1.0, gt=0)
    max_measurement_age_s: float = Field(
        1.0, gt=0, description="older vehicle states are not used as measurements"
    )
    max_gap_s: float = Field(5.0, gt=0, description="a longer gap between updates resets")
