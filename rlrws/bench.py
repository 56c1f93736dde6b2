"""Benchmark of the warner core: `python -m rlrws.bench --json FILE`.

A benchmark set of closed-loop approaches (a lone car on red, following and ignoring the
warning; green to red; a green pass; behind a lead that stops for the red) runs through the
real `Warner` (UKF + 10 s prediction + MPC) with the driver following a = -u/20. Measured:
- ukf_update_ms / prediction_10s_ms: every prediction timer tick (0.2 s) of those runs;
- cycle_ms: one UKF update + the 10 s prediction + one warning (MPC solve), back to back,
  at every warning tick;
- the MPC problems of those warning ticks, replayed in order (warm starts as in operation) on
  IPOPT and on every QP backend: time per MpcWarner.solve call (case set-up included) and
  max |u_qp - u_ipopt| over every horizon step. mpc_qp_* is the configured backend.
`run_core_bench()` returns the numbers for `rlrws-hil bench` to merge with the others'.
"""

from __future__ import annotations

import argparse
import json
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import get_args

import numpy as np
from rich.console import Console
from rich.table import Table

from rlrws.common.types import (
    Phase,
    PhaseEvent,
    SignalTiming,
    TrafficPrediction,
    VehicleState,
)
from rlrws.core.settings import WarnerSettings
from rlrws.core.warner import ProposedWarner
from rlrws.mpc import MpcResult, MpcSettings, MpcWarner
from rlrws.mpc.closed_loop import simulate
from rlrws.mpc.settings import QpBackend
from rlrws.prediction.predictor import TrafficPredictor

SIM_DT_S = 0.1
PREDICT_PERIOD_STEPS = 2  # 0.2 s
WARNING_PERIOD_STEPS = 10  # 1 s
DURATION_S = 30.0


@dataclass(frozen=True, slots=True)
class Approach:
    """One closed-loop run: the ego from x0 at v0, optionally behind a lead that stops."""

    name: str
    timing: SignalTiming
    x0_m: float = -250.0
    v0_mps: float = 24.6
    ignore_until_x_m: float | None = None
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
    Approach("single-red-ignore", RED, ignore_until_x_m=-40.0),
    Approach("green-to-red", GREEN_TO_RED),
    Approach("green-pass", GREEN, x0_m=-200.0),
    Approach("lead-red", RED, lead_gap_m=40.0),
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

    def __init__(self, settings: WarnerSettings) -> None:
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


def _lead_state(approach: Approach, t_s: float) -> VehicleState | None:
    """A lead that brakes uniformly from the start to stop 2.5 m before the bar."""
    if approach.lead_gap_m is None:
        return None
    x0, v0 = approach.x0_m + approach.lead_gap_m, approach.v0_mps
    decel = v0**2 / (2.0 * (-2.5 - x0))
    t_stop_s = v0 / decel
    t = min(t_s, t_stop_s)
    accel = -decel if t_s < t_stop_s else 0.0
    return VehicleState(t_s, x0 + v0 * t - 0.5 * decel * t**2, v0 - decel * t, accel)


def _run(approach: Approach, settings: WarnerSettings, runs: _Runs) -> None:
    predictor = _TimedPredictor(settings)
    warner = ProposedWarner(settings, predictor=predictor)
    warner.prepare()
    warner.observe_signal(approach.timing)
    problems: list[Problem] = []

    def on_step(t_s: float, ego: VehicleState) -> None:
        lead = _lead_state(approach, t_s)
        warner.observe_ego(ego)
        warner.observe_lead(lead)
        warner.observe_connected(() if lead is None else (lead,))
        tick = round(t_s / SIM_DT_S)
        if tick % PREDICT_PERIOD_STEPS == 0 and tick % WARNING_PERIOD_STEPS != 0:
            warner.predict(t_s)  # warning ticks predict inside the timed cycle

    def warn(t_s: float, ego: VehicleState) -> float:
        t0 = time.perf_counter()
        prediction = warner.predict(t_s)
        out = warner.warn(t_s)
        cycle_ms = 1e3 * (time.perf_counter() - t0)
        if warner.diagnostics.mpc is not None:
            runs.cycle_ms.append(cycle_ms)
            problems.append(Problem(t_s, ego, prediction, approach.timing))
        return out.value

    simulate(
        warn,
        approach.x0_m,
        approach.v0_mps,
        DURATION_S,
        warn_period_s=WARNING_PERIOD_STEPS * SIM_DT_S,
        sim_dt_s=SIM_DT_S,
        ignore_until_x_m=approach.ignore_until_x_m,
        on_step=on_step,
    )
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


def run_core_bench(settings: WarnerSettings | None = None) -> dict[str, float]:
    """Run the benchmark set; every number is in the returned dict (ms, ratios, counts)."""
    settings = settings or WarnerSettings()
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
    parser = argparse.ArgumentParser(prog="python -m rlrws.bench", description=__doc__)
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
