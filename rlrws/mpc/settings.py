"""Settings of the MPC warning: the paper's parameters plus the tuning the paper leaves open."""

from __future__ import annotations

from typing import Literal

from pydantic import ConfigDict, Field, field_validator

from rlrws.common.params import PAPER_MPC, PAPER_TRAFFIC, MpcParams
from rlrws.common.settings_file import StrictNumbers
from rlrws.mpc.driver_models import driver_model

QpBackend = Literal["qrqp", "proxqp", "piqp", "osqp", "qpoases"]
SolverChoice = Literal["auto", "qp", "ipopt"]


class MpcWeights(StrictNumbers):
    """Objective weights. The paper tunes w1..w3 empirically and gives no values; these are
    tuned on the single-red approach (tests/rlrws/mpc/test_mpc_warning.py) and checked in
    SUMO on the built-in scenarios (hil.run.mil) and on the full HIL runs (real processes,
    0.150 s links). The jerk weight is 0.5 for those HIL runs: with 0.005 the last
    warning before the stop spikes (single-red peaked at 1.28 m/s^2 against the 1.25 target,
    with a red v_ref braking of 1.0 m/s^2); with 0.5 it stays level.
    """

    model_config = ConfigDict(frozen=True, extra="forbid")

    accel: float = Field(1.0, ge=0, description="w1 on a^2")
    jerk: float = Field(0.5, ge=0, description="w2 on jerk^2")
    speed: float = Field(10.0, ge=0, description="w3 on (v - v_ref)^2")
    terminal_speed: float = Field(1e4, gt=0, description="w_v on gamma_v^2")
    terminal_position: float = Field(1e3, gt=0, description="w_x on gamma_x^2")
    red_slack: float = Field(1e5, gt=0, description="on the red-light constraint's slack^2")
    spacing_slack: float = Field(1e5, gt=0, description="on the spacing constraints' slack^2")


class MpcSettings(StrictNumbers):
    model_config = ConfigDict(frozen=True, extra="forbid")

    params: MpcParams = PAPER_MPC
    weights: MpcWeights = MpcWeights()
    v_free_mps: float = Field(PAPER_TRAFFIC.v0_mps, gt=0, description="v_ref on green")
    ref_decel_mps2: float = Field(
        0.6,
        gt=0,
        description="braking of the red v_ref profile when there is room for it; 0.6 starts "
        "a stop from 24.6 m/s about 500 m out, where SPaT arrives, so the warning begins as "
        "early as the paper's (before the yellow in single-green-to-red); 1.0 waited until "
        "about 300 m",
    )
    ref_blend_mps: float = Field(
        1.0, gt=0, description="width of the sigmoid blending free-flow and stopping speed"
    )
    stop_margin_m: float = Field(2.5, ge=0, description="where v_ref stops, before the bar")
    lead_speed_cap: bool = Field(
        True,
        description="cap the lead's predicted speed at the top speed it was seen at (this "
        "project's addition: the PW prediction lets a lead below v0 speed up to v0)",
    )
    stop_warning_floor: bool = Field(
        True,
        description="while the ego has to stop for a red and is not at rest, the value shown "
        "is at least the yellow band's start (this project's addition: the MPC eases off to a "
        "green when the ego needs less than 0.5 m/s^2 of braking, e.g. slowed by a queue the "
        "warner cannot see; rlrws.mpc.warning)",
    )
    replan_late_pass: bool = Field(
        True,
        description="a plan the case logic has pass before the red onset (the prediction "
        "gets the ego past the bar by then) that does not get there itself is solved again as "
        "a stop (this project's addition: the Payne-Whitham prediction relaxes the ego to the "
        "free-flow speed within a second, faster than any plan; without it the MPC plans a "
        "pass into the red, with acceleration advice; rlrws.mpc.warning)",
    )
    solver: SolverChoice = "auto"
    qp_backend: QpBackend = Field(
        "qpoases", description="fastest accurate backend measured by rlrws.bench (docs)"
    )
    driver_model: str = "linear"
    ipopt_tol: float = Field(1e-12, gt=0)
    ipopt_max_iter: int = Field(500, gt=0)

    @field_validator("driver_model")
    @classmethod
    def _known_model(cls, name: str) -> str:
        driver_model(name)
        return name
