"""Benchmark of the warner core: `python -m rlrws.bench --json FILE`.

A benchmark set of scripted approaches (a lone car stopping for a red, and one keeping its
speed through it; green to red; a green pass; behind a lead that stops for the red) runs
through the real `Warner` (UKF + 10 s prediction + MPC). The ego's path is scripted (a
uniform stop before the bar, or its speed kept), not driven by the warning: the closed loop
is the rig's (`hil.run.loop`), and the benchmark needs the MPC problems such approaches pose, the
same every run. Measured:
- ukf_update_ms / prediction_10s_ms: every prediction timer tick (0.2 s) of those runs;
- cycle_ms: one UKF update + the 10 s prediction + one warning (MPC solve), back to back,
  at every warning tick;
- the MPC problems of those warning ticks, replayed in order (warm starts as in operation) on
  IPOPT and on every QP backend: time per MpcWarner.solve call (case set-up included) and
  max |u_qp - u_ipopt| over every horizon step. mpc_qp_* is the configured backend.
`run_core_bench()` returns the numbers for `rlrws-hil bench` to merge with the others'.
"""

from __future__ import annotations

import json
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import get_args

import numpy as np
from rich.console import Console
from rich.table import Table

from rlrws.common.input_errors import OneLineParser
from rlrws.common.types import (
    Phase,
    PhaseEvent,
    SignalTiming,
    TrafficPrediction,
    VehicleState,
)
from rlrws.mpc import MpcResult, MpcSettings, MpcWarner
from rlrws.mpc.settings import QpBackend
from rlrws.prediction.predictor import TrafficPredictor
from rlrws.proposed.settings import ProposedSettings
from rlrws.proposed.warner import ProposedWarner

SIM_DT_S = 0.1
PREDICT_PERIOD_STEPS = 2  # 0.2 s
WARNING_PERIOD_STEPS = 10  # 1 s
DURATION_S = 30.0


STOP_X_M = -2.5
"""Where a car stopping for the red stops (2.5 m before the bar, the MPC's margin)."""


@dataclass(frozen=True, slots=True)
class Approach:
    """One scripted run: the ego from x0 at v0, stopping uniformly at `ego_stop_x_m` (None:
    keeping its speed), optionally behind a lead `lead_gap_m` ahead that stops at STOP_X_M."""

    name: str
    timing: SignalTiming
    x0_m: float = -250.0
    v0_mps: float = 24.6
    ego_stop_x_m: float | None = STOP_X_M
    lead_gap_m: float | None = None


RED = SignalTiming(0.0, (PhaseEvent(Phase.RED, likely_end_s=1000.0),))
GREEN_TO_RED = SignalTiming(
    0.0,
    (
        PhaseEvent(Phase.GREEN, likely_end_s=4.0),
        PhaseEvent(Phase.YELLOW, likely_end_s=7.0),
        PhaseEvent(Phase.RED, likely_end_s=60.0),
    ),
)
GREEN = SignalTiming(0.0, (PhaseEvent(Phase.GREEN, likely_end_s=100.0),))

APPROACHES: tuple[Approach, ...] = (
    Approach("single-red", RED),
    Approach("single-red-ignore", RED, ego_stop_x_m=None),
    Approach("green-to-red", GREEN_TO_RED),
    Approach("green-pass", GREEN, x0_m=-200.0, ego_stop_x_m=None),
    Approach("lead-red", RED, ego_stop_x_m=STOP_X_M - 40.0, lead_gap_m=40.0),
)


@dataclass(frozen=True, slots=True)
class Problem:
    """One warning tick's MPC input, recorded for the replay."""

    now_s: float
    ego: VehicleState
    prediction: TrafficPrediction | None
    timing: SignalTiming


class _TimedPredictor(TrafficPredictor):
    """The real predictor, timing each update and prediction."""

    def __init__(self, settings: ProposedSettings) -> None:
        super().__init__(settings.traffic, settings.predictor)
        self.update_ms: list[float] = []
        self.predict_ms: list[float] = []

    def update(
        self,
        now_s: float,
        ego: VehicleState,
        lead: VehicleState | None,
        connected: Sequence[VehicleState],
        signal: SignalTiming | None,
    ) -> None:
        t0 = time.perf_counter()
        super().update(now_s, ego, lead, connected, signal)
        self.update_ms.append(1e3 * (time.perf_counter() - t0))

    def predict(
        self,
        now_s: float,
        ego: VehicleState,
        lead: VehicleState | None,
        signal: SignalTiming | None,
    ) -> TrafficPrediction:
        t0 = time.perf_counter()
        out = super().predict(now_s, ego, lead, signal)
        self.predict_ms.append(1e3 * (time.perf_counter() - t0))
        return out


@dataclass
class _Runs:
    problems: list[list[Problem]] = field(default_factory=list)
    update_ms: list[float] = field(default_factory=list)
    predict_ms: list[float] = field(default_factory=list)
    cycle_ms: list[float] = field(default_factory=list)


def stopping_state(x0_m: float, v0_mps: float, stop_x_m: float | None, t_s: float) -> VehicleState:
    """A car from x0 at v0 braking uniformly from t = 0 to stop at `stop_x_m` (None: keeping
    its speed), at time t_s."""
    if stop_x_m is None:
        return VehicleState(t_s, x0_m + v0_mps * t_s, v0_mps)
    decel = v0_mps**2 / (2.0 * (stop_x_m - x0_m))
    if t_s >= v0_mps / decel:
        return VehicleState(t_s, stop_x_m, 0.0)  # stopped (no rounding below zero speed)
    return VehicleState(
        t_s, x0_m + v0_mps * t_s - 0.5 * decel * t_s**2, v0_mps - decel * t_s, -decel
    )


def _run(approach: Approach, settings: ProposedSettings, runs: _Runs) -> None:
    predictor = _TimedPredictor(settings)
    warner = ProposedWarner(settings, predictor=predictor)
    warner.prepare()
    warner.observe_signal(approach.timing)
    problems: list[Problem] = []
    for tick in range(round(DURATION_S / SIM_DT_S)):
        t_s = tick * SIM_DT_S
        ego = stopping_state(approach.x0_m, approach.v0_mps, approach.ego_stop_x_m, t_s)
        lead = None
        if approach.lead_gap_m is not None:
            lead_x0_m = approach.x0_m + approach.lead_gap_m
            lead = stopping_state(lead_x0_m, approach.v0_mps, STOP_X_M, t_s)
        warner.observe_ego(ego)
        warner.observe_lead(lead)
        warner.observe_connected(() if lead is None else (lead,))
        if tick % WARNING_PERIOD_STEPS != 0:
            if tick % PREDICT_PERIOD_STEPS == 0:
                warner.predict(t_s)  # warning ticks predict inside the timed cycle
            continue
        t0 = time.perf_counter()
        prediction = warner.predict(t_s)
        warner.warn(t_s)
        cycle_ms = 1e3 * (time.perf_counter() - t0)
        if warner.diagnostics.mpc is not None:
            runs.cycle_ms.append(cycle_ms)
            problems.append(Problem(t_s, ego, prediction, approach.timing))
    runs.problems.append(problems)
    runs.update_ms += predictor.update_ms
    runs.predict_ms += predictor.predict_ms


def _replay(
    problems: Sequence[Sequence[Problem]], settings: MpcSettings
) -> tuple[list[float], list[MpcResult], float]:
    """Solve every problem in order, one MpcWarner per approach (warm starts as in a run).

    Solvers are built (timed, third value: the first approach's build) before solving."""
    times_ms: list[float] = []
    results: list[MpcResult] = []
    build_ms: list[float] = []
    for approach in problems:
        warner = MpcWarner(settings)
        t0 = time.perf_counter()
        warner.prepare()
        build_ms.append(1e3 * (time.perf_counter() - t0))
        for p in approach:
            t0 = time.perf_counter()
            results.append(warner.solve(p.now_s, p.ego, p.prediction, p.timing))
            times_ms.append(1e3 * (time.perf_counter() - t0))
    return times_ms, results, build_ms[0]


def _max_abs_diff(a: Sequence[MpcResult], b: Sequence[MpcResult]) -> float:
    diffs = [
        float(np.max(np.abs(np.subtract(x.plan_u, y.plan_u))))
        for x, y in zip(a, b, strict=True)
        if x.ok and y.ok
    ]
    return max(diffs, default=float("nan"))


def _p(values: Sequence[float], q: float) -> float:
    return float(np.percentile(values, q)) if values else float("nan")


def run_core_bench(settings: ProposedSettings | None = None) -> dict[str, float]:
    """Run the benchmark set; every number is in the returned dict (ms, ratios, counts)."""
    settings = settings or ProposedSettings()
    runs = _Runs()
    for approach in APPROACHES:
        _run(approach, settings, runs)
    problems = runs.problems
    mpc = settings.mpc
    ipopt_ms, ipopt, ipopt_build_ms = _replay(problems, mpc.model_copy(update={"solver": "ipopt"}))
    out: dict[str, float] = {"mpc_problems": float(len(ipopt))}
    for backend in get_args(QpBackend):
        qp_ms, qp, build_ms = _replay(
            problems, mpc.model_copy(update={"solver": "qp", "qp_backend": backend})
        )
        out[f"mpc_{backend}_ms_p50"] = _p(qp_ms, 50)
        out[f"mpc_{backend}_ms_p99"] = _p(qp_ms, 99)
        out[f"mpc_{backend}_max_abs_u_diff"] = _max_abs_diff(qp, ipopt)
        out[f"mpc_{backend}_failures"] = float(sum(not r.ok for r in qp))
        out[f"mpc_{backend}_build_ms"] = build_ms
        if backend == mpc.qp_backend:
            out["mpc_qp_ms_p50"] = out[f"mpc_{backend}_ms_p50"]
            out["mpc_qp_ms_p99"] = out[f"mpc_{backend}_ms_p99"]
            out["mpc_max_abs_u_diff"] = out[f"mpc_{backend}_max_abs_u_diff"]
            out["mpc_qp_failures"] = out[f"mpc_{backend}_failures"]
            out["mpc_qp_solver_ms_p50"] = _p([r.solve_ms for r in qp], 50)
    out["mpc_ipopt_ms_p50"] = _p(ipopt_ms, 50)
    out["mpc_ipopt_ms_p99"] = _p(ipopt_ms, 99)
    out["mpc_ipopt_failures"] = float(sum(not r.ok for r in ipopt))
    out["mpc_ipopt_build_ms"] = ipopt_build_ms
    out["mpc_speedup"] = out["mpc_ipopt_ms_p50"] / out["mpc_qp_ms_p50"]
    out["ukf_update_ms_p50"] = _p(runs.update_ms, 50)
    out["ukf_update_ms_p99"] = _p(runs.update_ms, 99)
    out["prediction_10s_ms_p50"] = _p(runs.predict_ms, 50)
    out["prediction_10s_ms_p99"] = _p(runs.predict_ms, 99)
    out["cycle_ms_p50"] = _p(runs.cycle_ms, 50)
    out["cycle_ms_p99"] = _p(runs.cycle_ms, 99)
    return out


TARGETS = {
    "mpc_speedup": (">=", 20.0),
    "cycle_ms_p50": ("<=", 5.0),
    "ukf_update_ms_p50": ("<=", 1.0),
}


def _table(numbers: dict[str, float]) -> Table:
    table = Table(title="rlrws core benchmark")
    table.add_column("metric")
    table.add_column("value", justify="right")
    table.add_column("target")
    for key, value in numbers.items():
        target = ""
        if key in TARGETS:
            op, limit = TARGETS[key]
            met = value >= limit if op == ">=" else value <= limit
            target = f"{op} {limit:g} {'met' if met else 'MISSED'}"
        table.add_row(key, f"{value:.4g}", target)
    return table


def main(argv: Sequence[str] | None = None) -> int:
    parser = OneLineParser(prog="python -m rlrws.bench", description=__doc__)
    parser.add_argument("--json", type=Path, metavar="FILE", help="write the numbers here")
    args = parser.parse_args(argv)
    numbers = run_core_bench()
    Console().print(_table(numbers))
    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(numbers, indent=2, sort_keys=True) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
