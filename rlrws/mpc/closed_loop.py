"""A lone ego following (or ignoring) the warning: the closed loop of the paper's Section 4.2.

Used by the tests (single red light, ignoring driver) and by the benchmark (its problem set
is the situations such runs go through). The car integrates its driver model at 0.1 s on the
warning value it last received; a new value arrives every warning period. The stop bar is at
x = 0. `constant_speed_prediction` stands in for the traffic prediction of an empty road.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from rlrws.common.types import TrafficPrediction, VehicleState
from rlrws.mpc.driver_models import DriverModel, driver_model

WarnFn = Callable[[float, VehicleState], float]
"""(now_s, ego) -> warning value."""
StepFn = Callable[[float, VehicleState], None]
"""(now_s, ego) called every simulation step before any warning (observations, timers)."""


@dataclass(frozen=True, slots=True)
class ClosedLoopTrace:
    t_s: np.ndarray
    x_m: np.ndarray
    v_mps: np.ndarray
    a_mps2: np.ndarray
    warning_t_s: np.ndarray
    warning_value: np.ndarray

    def peak_decel_mps2(self) -> float:
        return float(-np.min(self.a_mps2, initial=0.0))


def constant_speed_prediction(
    now_s: float, ego: VehicleState, horizon_s: float = 10.0, dt_s: float = 0.1
) -> TrafficPrediction:
    """The ego keeps its speed, no lead, no traffic: what a prediction of an empty road says."""
    n = round(horizon_s / dt_s) + 1
    t = dt_s * np.arange(n)
    return TrafficPrediction(
        t0_s=now_s,
        dt_s=dt_s,
        ego_x_m=ego.x_m + ego.v_mps * t,
        ego_v_mps=np.full(n, ego.v_mps),
        lead_x_m=None,
        lead_v_mps=None,
        lead_x_std_m=None,
        cell_edges_m=np.array([ego.x_m, ego.x_m + 500.0]),
        density_veh_per_m=np.zeros(1),
        speed_mps=np.full(1, ego.v_mps),
    )


def simulate(
    warn: WarnFn,
    x0_m: float,
    v0_mps: float,
    duration_s: float,
    warn_period_s: float = 1.0,
    sim_dt_s: float = 0.1,
    driver: DriverModel | None = None,
    ignore_until_x_m: float | None = None,
    on_step: StepFn | None = None,
) -> ClosedLoopTrace:
    """Integrate the ego; with `ignore_until_x_m` the driver keeps its speed until that point."""
    driver = driver or driver_model("linear")
    steps_per_warning = round(warn_period_s / sim_dt_s)
    n = round(duration_s / sim_dt_s)
    x, v, a, u = x0_m, v0_mps, 0.0, 0.0
    ts, xs, vs, accels, wt, wv = [], [], [], [], [], []
    for i in range(n):
        t = i * sim_dt_s
        if on_step is not None:
            on_step(t, VehicleState(t, x, v, a))
        if i % steps_per_warning == 0:
            u = warn(t, VehicleState(t, x, v, a))
            wt.append(t)
            wv.append(u)
        ignoring = ignore_until_x_m is not None and x < ignore_until_x_m
        a_cmd = 0.0 if ignoring else float(driver.accel(u, x, v))
        v_next = max(v + a_cmd * sim_dt_s, 0.0)
        a = (v_next - v) / sim_dt_s
        x += 0.5 * (v + v_next) * sim_dt_s
        v = v_next
        ts.append(t + sim_dt_s)
        xs.append(x)
        vs.append(v)
        accels.append(a)
    return ClosedLoopTrace(
        t_s=np.array(ts),
        x_m=np.array(xs),
        v_mps=np.array(vs),
        a_mps2=np.array(accels),
        warning_t_s=np.array(wt),
        warning_value=np.array(wv),
    )
