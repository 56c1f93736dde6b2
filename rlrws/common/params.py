"""The paper's parameters (Table 2 and Sections 3, A), in one place.

Every component reads its defaults from here so the numbers of the paper appear once.
Units are in the names.
"""

from __future__ import annotations

from pydantic import ConfigDict, Field

from rlrws.common.settings_file import StrictNumbers


class TrafficParams(StrictNumbers):
    """Payne-Whitham model and triangular fundamental diagram (Appendix A, Table 2)."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    v0_mps: float = Field(24.6, gt=0, description="free-flow speed")
    c_mps: float = Field(10.14, gt=0, description="congested-branch slope of the diagram")
    rho_jam_veh_per_m: float = Field(0.130, gt=0, description="jam density, 130 veh/km")
    tau_s: float = Field(1.0, gt=0, description="speed adaptation time")
    c0_mps: float = Field(10.14, gt=0, description="traffic pressure constant")
    epsilon_veh_per_m: float = Field(1e-3, gt=0, description="avoids a zero denominator")
    cell_m: float = Field(20.0, gt=0, description="cell length dx")
    window_m: float = Field(500.0, gt=0, description="road section ahead of the ego")
    dt_s: float = Field(0.1, gt=0, description="model time step")
    horizon_s: float = Field(10.0, gt=0, description="prediction horizon")
    update_period_s: float = Field(0.2, gt=0, description="UKF update / prediction period")


class MpcParams(StrictNumbers):
    """MPC warning (Section 3.2, Table 2)."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    dt_s: float = Field(0.2, gt=0, description="Euler step")
    horizon_s: float = Field(10.0, gt=0)
    u_min: float = -20.0
    u_max: float = 100.0
    v_max_mps: float = Field(24.6 * 1.2, gt=0)
    a_max_mps2: float = Field(2.6, gt=0, description="acceleration bound")
    b_mps2: float = Field(4.5, gt=0, description="comfortable braking bound")
    h_min_s: float = 1.5
    d_min_m: float = 2.5
    d_max_m: float = 5 * 24.6
    gap_min_m: float = 2.5
    tau_tl_s: float = Field(1.0, ge=0, description="desired time headway to a red light")
    beta: float = Field(1.0, ge=0, description="confidence multiplier on the lead's sigma")
    update_period_s: float = Field(1.0, gt=0, description="warning update period")


class BaselineSettings(StrictNumbers):
    """The single-stage baseline of Section 5.1 (Gelbal et al. 2020; `rlrws.baseline`).

    `decel_mps2` is the fixed comfortable deceleration the baseline advises (it has no model
    of how hard to brake); `stopped_below_mps` is this project's addition for a car at rest,
    where Gelbal's t_veh = d / v is infinite.
    """

    model_config = ConfigDict(frozen=True, extra="forbid")

    decel_mps2: float = Field(3.0, gt=0, description="advised deceleration while warning")
    stopped_below_mps: float = Field(
        0.5, ge=0, description="slower than this the ego is at rest: warned unless green"
    )


class ColorBands(StrictNumbers):
    """Display colour thresholds (Table 1 of Section 3.3)."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    yellow_from: float = 10.0
    red_above: float = 60.0


PAPER_TRAFFIC = TrafficParams()
PAPER_MPC = MpcParams()
