"""Metrics of one run, their acceptance checks, and the deterministic `metrics.json`.

`compute_metrics` is pure: the trajectory, the warnings the rig received and the oracle's
verdict in, a JSON-ready dict out. Every float in it is rounded to fixed decimals so that in
lockstep the same scenario and seed give the same bytes.

Determinism: compute times (the warner's cycle times, deadline misses) are wall-clock
measurements and differ between runs. They always go to `timing.json` (`compute_timing`).
`metrics.json` carries the keys `cycle_ms_p50`, `cycle_ms_p99` and `deadline_misses` too, but
only in realtime mode, where compute time is part of the outcome; in lockstep the rig waits
for every node, a deadline cannot be missed by construction, and those keys are null, so
`metrics.json` is byte-identical for the same scenario and seed.

Definitions (positions relative to the ego's stop bar, negative before it). The oracle
(hil.judge.oracle) is the one judge of what happened at the bar, so these come from its result:
red_light_violation, collision, stopped_before_bar, stop_gap_m (at its first stop on red or
yellow), peak_decel_mps2 (positive), min_time_headway_s (gap / ego speed while the ego moves).
Computed here from the trajectory and the warnings:
- peak_jerk_mps3: the largest |da/dt| between consecutive steps.
- min_ttc_s: min of gap / (ego speed - lead speed) over steps with a lead where it closes.
- Warning metrics read only the decisions that gave advice (one without has colour "none").
- warning_max: the largest u shown.
- warning_color_changes: changes of the shown colour between consecutive decisions.
- first_warning_t_s: the first decision with a yellow-or-red value (u >= yellow_from).
- first_spat_t_s: the first decision that used a SPaT (the warner had signal timing).
- first_yellow_t_s: the first step whose ego signal (as SUMO ran it) was yellow.
- first_warning_after_spat_s: first_warning_t_s - first_spat_t_s ("warns as soon as SPaT").
- first_warning_lead_s: from the first yellow-or-red warning to the ego's stop-bar event, the
  earlier of its crossing of the bar and its stop before it (the oracle's times); positive
  means the warning came before. Null without such a warning or event.
- spat_age_ms_p50: median over decisions of the decision time minus the creation time of
  the SPaT it used.
- cycle_ms_p50/p99, deadline_misses: over decisions where the solver ran (ok, fallback).
- warning age at a step: the run's clock when the simulated driver acts on the step (lockstep:
  the step's time; realtime: the wall clock on the run's epoch, read just before the driver
  acts) minus the creation time (`created_s`, on the same clock) of the latest warning
  delivered to the rig. Taken at every step the driver acts (the ego in the network) from the
  first warning delivered on (hil.run.loop.WarningAges). Deterministic in lockstep, so defined in
  both modes.
- warning_age_ms_p99: the 99th percentile of those ages, in ms (null without a warning).
- late_warnings: the number of those steps (0.1 s each) at which the warning was older than
  `max_warning_age_s` (hil.sim.drivers.MAX_WARNING_AGE_S, 1.5 s): the driver had no fresh warning
  and drove as without one. A warner that stalls for 5 s gives about 40 such steps.
- warning_quality: every step's shown warning scored against the ground truth of need
  (hil.judge.quality, docs/oracle.md), plus warn_after_spat_s (= first_warning_after_spat_s).
- surrogate_safety: the surrogate safety measures of the trajectory (hil.judge.surrogate,
  docs/oracle.md): ttc_min_s, drac_max_mps2, ttc_exposure_s, dilemma_at_yellow, with the need
  oracle's t_r and b_c and this TTC's closing-speed threshold.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any, Literal

import numpy as np
from pydantic import ConfigDict, Field

from hil.judge.need import Need
from hil.judge.oracle import OracleResult
from hil.judge.quality import NeedStep, QualitySettings, warning_quality
from hil.judge.surrogate import SurrogateSettings, surrogate_measures
from hil.scenarios.metric_names import TIMING_KEYS
from hil.scenarios.model import Check, CheckTypeError
from hil.sim.drivers import MAX_WARNING_AGE_S
from hil.sim.trajectory import TrajectoryRow
from hil.sim.warning import ReceivedWarning
from rlrws.common.display import NO_COLOR
from rlrws.common.params import ColorBands, MpcParams
from rlrws.common.settings_file import StrictNumbers
from rlrws.common.types import Phase

METRICS_SCHEMA = "rlrws-hil/metrics/1"
TIMING_SCHEMA = "rlrws-hil/timing/1"
FLOAT_DECIMALS = 4

Mode = Literal["lockstep", "realtime"]


class MetricsSettings(StrictNumbers):
    """Thresholds of the metric definitions; defaults follow the paper's parameters."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    closing_speed_mps: float = Field(
        0.01, gt=0, description="TTC is taken only above this closing speed"
    )
    yellow_from: float = Field(ColorBands().yellow_from, description="first yellow value of u")
    cycle_deadline_ms: float = Field(
        1000.0 * MpcParams().update_period_s, gt=0, description="one warning period"
    )
    max_warning_age_s: float = Field(
        MAX_WARNING_AGE_S, gt=0, description="an older warning is late (the driver's limit)"
    )
    quality: QualitySettings = QualitySettings()


@dataclass(frozen=True, slots=True)
class RunInfo:
    """Identity of a run, copied into metrics.json."""

    scenario: str
    warner: str
    driver: str
    mode: Mode
    seed: int | None


def round_metric(value: float | None, decimals: int = FLOAT_DECIMALS) -> float | None:
    """Fixed-decimal float for JSON (None stays None); -0 becomes 0."""
    if value is None:
        return None
    if not math.isfinite(value):
        raise ValueError(f"metric value is not finite: {value!r}")
    rounded = round(float(value), decimals)
    return 0.0 if rounded == 0 else rounded


def _percentile(values: Sequence[float], q: float) -> float | None:
    return float(np.percentile(np.asarray(values, dtype=float), q)) if values else None


def _peak_jerk(rows: Sequence[TrajectoryRow]) -> float:
    peak = 0.0
    for prev, cur in zip(rows, rows[1:], strict=False):
        dt = cur.t_s - prev.t_s
        if dt > 0:
            peak = max(peak, abs(cur.a_mps2 - prev.a_mps2) / dt)
    return peak


def _min_ttc_s(rows: Sequence[TrajectoryRow], settings: MetricsSettings) -> float | None:
    ttcs = []
    for row in rows:
        gap = row.gap_m()
        if gap is None or row.lead_v_mps is None:
            continue
        closing = row.v_mps - row.lead_v_mps
        if closing > settings.closing_speed_mps:
            ttcs.append(max(gap, 0.0) / closing)
    return min(ttcs) if ttcs else None


def _color_changes(advice: Sequence[ReceivedWarning]) -> int:
    return sum(1 for a, b in zip(advice, advice[1:], strict=False) if a.color != b.color)


def compute_metrics(
    rows: Sequence[TrajectoryRow],
    warnings: Sequence[ReceivedWarning],
    verdict: OracleResult,
    info: RunInfo,
    settings: MetricsSettings | None = None,
    warning_ages_s: Sequence[float | None] | None = None,
) -> dict[str, Any]:
    """The metrics of one run (without `acceptance`, added by `evaluate_acceptance`).
    `warning_ages_s`: the age of the warning at each step the driver acted
    (`hil.run.loop.WarningAges`; None: not measured, the age metrics are null)."""
    settings = settings or MetricsSettings()
    if not rows:
        raise ValueError(f"run {info.scenario}: the trajectory has no rows")
    warnings = sorted(warnings, key=lambda w: w.t_s)
    bad = [w.t_s for w in warnings if not math.isfinite(w.value)]
    if bad:
        raise ValueError(f"run {info.scenario}: warning value not finite at t_s={bad[0]}")

    summary, first_warning_t = _warning_summary(warnings, settings)
    bar_events = [t for t in (verdict.crossed_bar_s, verdict.stop_t_s) if t is not None]
    bar_event_t = min(bar_events) if bar_events else None
    metrics: dict[str, Any] = {
        "schema": METRICS_SCHEMA,
        "scenario": info.scenario,
        "warner": info.warner,
        "driver": info.driver,
        "mode": info.mode,
        "seed": info.seed,
        "steps": len(rows),
        "duration_s": round_metric(rows[-1].t_s - rows[0].t_s),
        "red_light_violation": verdict.red_light_violation,
        "collision": verdict.collision,
        "stopped_before_bar": verdict.stopped_before_bar,
        "stop_gap_m": round_metric(verdict.stop_gap_m),
        "peak_decel_mps2": round_metric(max(0.0, verdict.peak_decel_mps2)),
        "peak_jerk_mps3": round_metric(_peak_jerk(rows)),
        "min_time_headway_s": round_metric(verdict.min_time_headway_s),
        "min_ttc_s": round_metric(_min_ttc_s(rows, settings)),
        "has_lead": any(r.has_lead for r in rows),
        "first_yellow_t_s": round_metric(next((r.t_s for r in rows if r.signal == "Y"), None)),
        **summary,
        "first_warning_lead_s": round_metric(_diff(bar_event_t, first_warning_t)),
        "warning_quality": _quality(rows, warnings, verdict, settings, summary),
        "surrogate_safety": compute_surrogate_safety(rows, settings),
        **_warning_age(warning_ages_s, settings),
    }
    timing = compute_timing(warnings, settings)
    for key in TIMING_KEYS:
        metrics[key] = timing[key] if info.mode == "realtime" else None
    return metrics


def _warning_age(
    ages_s: Sequence[float | None] | None, settings: MetricsSettings
) -> dict[str, Any]:
    """warning_age_ms_p99 and late_warnings over the steps the driver had a warning."""
    if ages_s is None:
        return {"warning_age_ms_p99": None, "late_warnings": None}
    shown = [a for a in ages_s if a is not None]
    p99_s = _percentile(shown, 99)
    return {
        "warning_age_ms_p99": round_metric(None if p99_s is None else 1000.0 * p99_s),
        "late_warnings": sum(1 for a in shown if a > settings.max_warning_age_s),
    }


def _diff(a: float | None, b: float | None) -> float | None:
    return None if a is None or b is None else a - b


def _warning_summary(
    warnings: Sequence[ReceivedWarning], settings: MetricsSettings
) -> tuple[dict[str, Any], float | None]:
    """The warning metrics that need no trajectory (sorted warnings in), and the time of the
    first warning unrounded."""
    advice = [w for w in warnings if w.color != NO_COLOR]
    warned = [w for w in advice if w.value >= settings.yellow_from]
    with_spat = [w for w in warnings if w.spat_stamp_s is not None]
    first_warning_t = warned[0].t_s if warned else None
    first_spat_t = with_spat[0].t_s if with_spat else None
    spat_ages_ms = [1000.0 * (w.t_s - w.spat_stamp_s) for w in with_spat]  # type: ignore[operator]
    summary = {
        "warning_count": len(warnings),
        "warning_max": round_metric(max(w.value for w in advice)) if advice else None,
        "warning_color_changes": _color_changes(advice),
        "first_warning_t_s": round_metric(first_warning_t),
        "first_spat_t_s": round_metric(first_spat_t),
        "first_warning_after_spat_s": round_metric(_diff(first_warning_t, first_spat_t)),
        "spat_age_ms_p50": round_metric(_percentile(spat_ages_ms, 50)),
    }
    return summary, first_warning_t


def _quality(
    rows: Sequence[TrajectoryRow],
    warnings: Sequence[ReceivedWarning],
    verdict: OracleResult,
    settings: MetricsSettings,
    summary: Mapping[str, Any],
) -> dict[str, Any]:
    quality = compute_warning_quality(rows, warnings, verdict, settings.quality)
    quality["warn_after_spat_s"] = summary["first_warning_after_spat_s"]
    return quality


def compute_surrogate_safety(
    rows: Sequence[TrajectoryRow], settings: MetricsSettings
) -> dict[str, Any]:
    """`surrogate_safety` of metrics.json: hil.judge.surrogate's measures, floats rounded, with
    the need oracle's constants and the closing-speed threshold of `min_ttc_s`."""
    own = SurrogateSettings(
        closing_speed_mps=settings.closing_speed_mps, need=settings.quality.need
    )
    measures = surrogate_measures(rows, own)
    return {k: round_metric(v) if isinstance(v, float) else v for k, v in measures.items()}


def shadow_metrics(
    rows: Sequence[TrajectoryRow],
    warnings: Sequence[ReceivedWarning],
    verdict: OracleResult,
    settings: MetricsSettings | None = None,
) -> dict[str, Any]:
    """A shadow warner's metrics along the run's trajectory (which it did not drive): its
    warning metrics and their quality, scored as if its warnings had been shown."""
    settings = settings or MetricsSettings()
    warnings = sorted(warnings, key=lambda w: w.t_s)
    summary, _ = _warning_summary(warnings, settings)
    shown = shown_rows(rows, warnings)
    return {**summary, "warning_quality": _quality(shown, warnings, verdict, settings, summary)}


def shown_rows(
    rows: Sequence[TrajectoryRow], warnings: Sequence[ReceivedWarning]
) -> list[TrajectoryRow]:
    """The trajectory with each step's u and colour taken from `warnings` (sorted): the
    latest one at or before the step, as the rig shows the driver the latest it received."""
    out: list[TrajectoryRow] = []
    latest: ReceivedWarning | None = None
    k = 0
    for row in rows:
        while k < len(warnings) and warnings[k].t_s <= row.t_s + 1e-9:
            latest, k = warnings[k], k + 1
        u, color = (latest.value, latest.color) if latest else (None, None)
        out.append(replace(row, u=u, color=color))
    return out


def need_steps(rows: Sequence[TrajectoryRow], verdict: OracleResult) -> list[NeedStep]:
    """The trajectory's steps with the oracle's need at each and the warning shown then.

    A step lasts from its row to the next (the last as long as the one before), and the
    warning shown at a row is what the driver sees over it; a row's `signal` is the state
    that governed the step ending at it, so the signal over a step is the next row's (the
    last row's own). A warning that turns green at the instant the light does is thus not
    shown at a red."""
    needs = dict(verdict.needs)
    times = [row.t_s for row in rows]
    dts = [b - a for a, b in zip(times, times[1:], strict=False)]
    dts.append(dts[-1] if dts else 0.0)
    signals = [Phase(row.signal) for row in rows[1:]]
    signals.extend(Phase(row.signal) for row in rows[-1:])
    return [
        NeedStep(
            r.t_s, r.x_m, r.v_mps, needs.get(r.t_s, Need.NONE), r.u, r.color, dt_s, signal, left
        )
        for r, dt_s, signal, left in zip(
            rows, dts, signals, red_left_s(times, signals), strict=True
        )
    ]


def red_left_s(times_s: Sequence[float], signals: Sequence[Phase]) -> list[float]:
    """For each step (its start time, the signal over it), how long the signal stays red from
    the step's start: 0 where it is not red, inf where the red lasts to the end of the run;
    in one walk from the end."""
    out = [0.0] * len(times_s)
    end_s = math.inf
    for k in range(len(times_s) - 1, -1, -1):
        if signals[k] is not Phase.RED:
            end_s = times_s[k]
        else:
            out[k] = end_s - times_s[k]
    return out


def compute_warning_quality(
    rows: Sequence[TrajectoryRow],
    warnings: Sequence[ReceivedWarning],
    verdict: OracleResult,
    settings: QualitySettings,
) -> dict[str, Any]:
    """`warning_quality` of metrics.json: hil.judge.quality's scores, floats rounded."""
    scores = warning_quality(need_steps(rows, verdict), warnings, settings)
    return {k: round_metric(v) if isinstance(v, float) else v for k, v in scores.items()}


def compute_timing(
    warnings: Sequence[ReceivedWarning], settings: MetricsSettings | None = None
) -> dict[str, Any]:
    """Compute-time statistics of the warner's cycles, for `timing.json` (never deterministic).

    Cycles are the decisions where the solver ran; one misses its deadline when its compute
    time exceeds one warning period.
    """
    settings = settings or MetricsSettings()
    cycle_ms = [w.solve_ms for w in warnings if w.solved and math.isfinite(w.solve_ms)]
    return {
        "schema": TIMING_SCHEMA,
        "cycles": len(cycle_ms),
        "cycle_deadline_ms": round_metric(settings.cycle_deadline_ms),
        "cycle_ms_p50": round_metric(_percentile(cycle_ms, 50)),
        "cycle_ms_p99": round_metric(_percentile(cycle_ms, 99)),
        "cycle_ms_max": round_metric(max(cycle_ms)) if cycle_ms else None,
        "deadline_misses": sum(1 for c in cycle_ms if c > settings.cycle_deadline_ms),
    }


REALTIME_CHECKS = (
    Check(
        name="at most 0.5 s without a fresh warning at the driver (realtime)",
        metric="late_warnings",
        op="<=",
        limit=5,
    ),
    Check(
        name="warnings at most 1.25 s old at the driver, p99 (realtime)",
        metric="warning_age_ms_p99",
        op="<=",
        limit=1250.0,
    ),
)
"""What every realtime run with a warner is also judged on: a warner that stalls, or whose
warnings come late, fails the run. 1.25 s is the 1 s warning period plus room for compute and
transport; five late steps (0.5 s) leave room for a warning delayed by a loaded machine (one
late step in a normal 40 s run at load average 4.7), a 1 s stall already gives about ten."""


def run_checks(checks: Sequence[Check], realtime_warner: bool) -> tuple[Check, ...]:
    """A run's acceptance checks: the scenario's, and for a realtime run with a warner each of
    `REALTIME_CHECKS` on a metric the scenario does not check itself (lockstep, and a run
    without a warner, keep the scenario's alone)."""
    if not realtime_warner:
        return tuple(checks)
    own = {c.metric for c in checks}
    return (*checks, *(c for c in REALTIME_CHECKS if c.metric not in own))


def lookup_metric(metrics: Mapping[str, Any], dotted: str) -> tuple[bool, Any]:
    """(found, value) of a metric name; dots reach into sub-objects (`timing.x`)."""
    value: Any = metrics
    for part in dotted.split("."):
        if not isinstance(value, Mapping) or part not in value:
            return False, None
        value = value[part]
    return True, value


def evaluate_acceptance(metrics: Mapping[str, Any], checks: Sequence[Check]) -> dict[str, Any]:
    """The `acceptance` object: every check with its value, and whether all passed.

    A check fails when its metric is null (not applicable counts as not shown) or unknown,
    or when its value is not of its limit's kind (`Check.passes`: a boolean against a number);
    the last two also get an `error` saying so, so a typo in a scenario file shows in
    metrics.json instead of aborting the run after it has been run.
    """
    results: list[dict[str, Any]] = []
    for check in checks:
        found, value = lookup_metric(metrics, check.metric)
        result: dict[str, Any] = {
            "name": check.name,
            "metric": check.metric,
            "op": check.op,
            "value": value,
            "limit": check.limit,
            "passed": False,
        }
        if not found:
            result["error"] = f"no metric {check.metric!r} in metrics.json"
        elif value is not None:
            try:
                result["passed"] = check.passes(value)
            except CheckTypeError as err:
                result["error"] = str(err)
        results.append(result)
    return {"passed": all(r["passed"] for r in results), "checks": results}


def dumps_json(data: Mapping[str, Any]) -> str:
    """The canonical text of metrics.json / timing.json: sorted keys, no NaN, final newline."""
    try:
        return json.dumps(data, sort_keys=True, indent=2, allow_nan=False) + "\n"
    except ValueError as exc:
        raise ValueError(f"metrics hold a value JSON cannot carry: {exc}") from exc


def write_json(path: Path, data: Mapping[str, Any]) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(dumps_json(data), encoding="utf-8")


def read_metrics(path: Path) -> dict[str, Any]:
    """Read a metrics.json, with an error naming the file when it is missing or not JSON."""
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise ValueError(f"{path}: no such metrics file") from None
    except json.JSONDecodeError as exc:
        raise ValueError(f"{path}: not JSON: {exc}") from None
    if not isinstance(data, dict) or data.get("schema") != METRICS_SCHEMA:
        raise ValueError(f"{path}: not a metrics file (schema {METRICS_SCHEMA} expected)")
    return data
