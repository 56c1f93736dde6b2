"""The paper's reproduction targets, judged across a suite's outcomes.

They compare runs of the same suite with each other (for instance the proposed warner's peak
deceleration against the SUMO-default ego's on the same scenario), so they are computed from
the outcomes, not inside any single run; `hil.writeup.suite_report` writes them up.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from pydantic import ConfigDict, Field

from hil.scenarios.metric_names import metric_unit
from hil.suite.matrix import BASELINE, PROPOSED, RED_RUNNER, SUMO_DEFAULT, RunOutcome
from rlrws.common.settings_file import StrictNumbers


class ReproductionSettings(StrictNumbers):
    """Which scenarios and variants the targets read, and the paper's limits."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    single_red: str = "single-red"
    single_green_to_red: str = "single-green-to-red"
    platoon_green_to_red: str = "platoon-green-to-red"
    red_runner_scenario: str = "single-red"
    red_runner: str = RED_RUNNER.name
    proposed: str = PROPOSED.name
    baseline: str = BASELINE.name
    sumo_default: str = SUMO_DEFAULT.name
    compliant_driver: str = "compliant"
    peak_decel_max_mps2: float = Field(1.25, gt=0)
    peak_decel_reduction_min: float = Field(0.722, gt=0, lt=1, description="paper: 72.2 %")
    min_time_headway_s: float = Field(1.0, gt=0)
    spat_warning_tolerance_s: float = Field(
        1.0, ge=0, description="'as soon as SPaT': within one warning period of the first SPaT"
    )


@dataclass(frozen=True, slots=True)
class TargetResult:
    """One reproduction target: what was measured against what limit."""

    name: str
    passed: bool
    value: str
    limit: str
    detail: str = ""


def format_value(value: Any) -> str:
    """A metric as a report's cell: – for none, yes/no, two decimals."""
    if value is None:
        return "–"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, float):
        return f"{value:.2f}"
    return str(value)


def with_unit(value: Any, metric: str) -> str:
    """A value of `metric` as a report's cell (`format_value`) with its unit (`metric_unit`):
    `1.25 m/s²`; a boolean is yes/no, none a dash, neither with a unit."""
    text = format_value(value)
    unit = metric_unit(metric)
    numeric = isinstance(value, int | float) and not isinstance(value, bool)
    return f"{text} {unit}" if unit and numeric else text


class _Runs:
    """Metrics of the completed runs by (scenario, variant)."""

    def __init__(self, outcomes: Sequence[RunOutcome]) -> None:
        self._metrics = {
            (o.spec.scenario, o.spec.variant.name): o.metrics
            for o in outcomes
            if o.ok and o.metrics
        }

    def get(self, scenario: str, variant: str) -> Mapping[str, Any] | None:
        return self._metrics.get((scenario, variant))

    def of_variant(self, variant: str) -> list[tuple[str, Mapping[str, Any]]]:
        return [(s, m) for (s, v), m in self._metrics.items() if v == variant]


def _missing(name: str, limit: str, runs: _Runs, *pairs: tuple[str, str]) -> TargetResult:
    absent = [f"{s}/{v}" for s, v in pairs if runs.get(s, v) is None]
    return TargetResult(name, False, "–", limit, f"no completed run: {', '.join(absent)}")


def _single_red_targets(runs: _Runs, cfg: ReproductionSettings) -> list[TargetResult]:
    sr = cfg.single_red
    prop = runs.get(sr, cfg.proposed)
    names = [
        (f"{sr}: no violation", "no", "red_light_violation", lambda v: v is False),
        (f"{sr}: stopped before the bar", "yes", "stopped_before_bar", lambda v: v is True),
        (
            f"{sr}: peak decel",
            f"<= {cfg.peak_decel_max_mps2} m/s²",
            "peak_decel_mps2",
            lambda v: v is not None and v <= cfg.peak_decel_max_mps2,
        ),
    ]
    out = [
        TargetResult(name, bool(ok(prop.get(key))), with_unit(prop.get(key), key), limit)
        if prop
        else _missing(name, limit, runs, (sr, cfg.proposed))
        for name, limit, key, ok in names
    ]
    name = f"{sr}: peak decel reduction vs {cfg.sumo_default}"
    limit = f">= {cfg.peak_decel_reduction_min:.1%}"
    ref = runs.get(sr, cfg.sumo_default)
    if not prop or not ref:
        out.append(_missing(name, limit, runs, (sr, cfg.proposed), (sr, cfg.sumo_default)))
    elif prop.get("peak_decel_mps2") is None or not ref.get("peak_decel_mps2"):
        detail = "no peak decel in a run, or the SUMO-default ego never braked"
        out.append(TargetResult(name, False, "–", limit, detail))
    else:
        reduction = 1.0 - prop["peak_decel_mps2"] / ref["peak_decel_mps2"]
        detail = f"{prop['peak_decel_mps2']:.2f} vs {ref['peak_decel_mps2']:.2f} m/s²"
        out.append(
            TargetResult(
                name, reduction >= cfg.peak_decel_reduction_min, f"{reduction:.1%}", limit, detail
            )
        )
    return out


def _compliant_targets(runs: _Runs, cfg: ReproductionSettings) -> list[TargetResult]:
    limit = f"no violation, no collision, min headway > {cfg.min_time_headway_s} s with a lead"
    compliant = [
        (s, m) for s, m in runs.of_variant(cfg.proposed) if m.get("driver") == cfg.compliant_driver
    ]
    if not compliant:
        name = f"scenarios with the {cfg.compliant_driver} driver"
        return [_missing(name, limit, runs, ("*", f"{cfg.proposed} ({cfg.compliant_driver})"))]
    out = []
    for scenario, m in compliant:
        headway = m.get("min_time_headway_s")
        headway_ok = m.get("has_lead") is False or (
            headway is not None and headway > cfg.min_time_headway_s
        )
        ok = m.get("red_light_violation") is False and m.get("collision") is False and headway_ok
        value = (
            f"violation {format_value(m.get('red_light_violation'))}, "
            f"collision {format_value(m.get('collision'))}, "
            f"headway {format_value(headway)} s"
        )
        out.append(TargetResult(f"{scenario}: compliant driver safe", ok, value, limit))
    return out


def _warning_time_targets(runs: _Runs, cfg: ReproductionSettings) -> list[TargetResult]:
    out = []
    limit = f"first warning <= {cfg.spat_warning_tolerance_s} s after the first SPaT"
    for scenario in (cfg.single_red, cfg.single_green_to_red):
        name = f"{scenario}: baseline warns as soon as SPaT is received"
        base = runs.get(scenario, cfg.baseline)
        if not base:
            out.append(_missing(name, limit, runs, (scenario, cfg.baseline)))
            continue
        after = base.get("first_warning_after_spat_s")
        ok = after is not None and after <= cfg.spat_warning_tolerance_s
        out.append(TargetResult(name, ok, f"{format_value(after)} s", limit))
    sg = cfg.single_green_to_red
    name = f"{sg}: the proposed warning begins before the yellow"
    limit = "proposed first warning before the ego's light turns yellow (the paper, 5.3.2)"
    prop = runs.get(sg, cfg.proposed)
    if not prop:
        out.append(_missing(name, limit, runs, (sg, cfg.proposed)))
    else:
        t_warn, t_yellow = prop.get("first_warning_t_s"), prop.get("first_yellow_t_s")
        ok = t_warn is not None and t_yellow is not None and t_warn < t_yellow
        value = f"warning {format_value(t_warn)} s, yellow {format_value(t_yellow)} s"
        out.append(TargetResult(name, ok, value, limit))
    pg = cfg.platoon_green_to_red
    name = f"{pg}: proposed warns earlier than the baseline"
    limit = "proposed first warning before the baseline's (or the baseline never warns)"
    prop, base = runs.get(pg, cfg.proposed), runs.get(pg, cfg.baseline)
    if not prop or not base:
        out.append(_missing(name, limit, runs, (pg, cfg.proposed), (pg, cfg.baseline)))
    else:
        t_prop, t_base = prop.get("first_warning_t_s"), base.get("first_warning_t_s")
        ok = t_prop is not None and (t_base is None or t_prop < t_base)
        value = f"proposed {format_value(t_prop)} s, baseline {format_value(t_base)} s"
        out.append(TargetResult(name, ok, value, limit))
    return out


def _red_runner_target(runs: _Runs, cfg: ReproductionSettings) -> TargetResult:
    scenario, variant = cfg.red_runner_scenario, cfg.red_runner
    name = f"{scenario}/{variant}: the violation is detected"
    m = runs.get(scenario, variant)
    if not m:
        return _missing(name, "yes", runs, (scenario, variant))
    violation = m.get("red_light_violation")
    return TargetResult(name, violation is True, format_value(violation), "yes")


def evaluate_targets(
    outcomes: Sequence[RunOutcome], settings: ReproductionSettings | None = None
) -> list[TargetResult]:
    """Every reproduction target, judged across the suite's runs; a missing run fails it."""
    cfg = settings or ReproductionSettings()
    runs = _Runs(outcomes)
    return [
        *_single_red_targets(runs, cfg),
        *_compliant_targets(runs, cfg),
        _red_runner_target(runs, cfg),
        *_warning_time_targets(runs, cfg),
    ]
