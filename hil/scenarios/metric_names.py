"""The names of the metrics in a run's `metrics.json`: what an acceptance check may name.

`hil.judge.metrics.compute_metrics` and `shadow_metrics` produce exactly these keys (a test holds
them to it), so a scenario's check on a misspelt metric is refused when the scenario is loaded
(`hil.scenarios.model`) instead of failing with value None after the run. Dotted names reach
into the sub-objects: `warning_quality.<score>`, `surrogate_safety.<measure>`,
`shadows.<warner>.<summary metric>` or `shadows.<warner>.warning_quality.<score>` for a
registered warner run as a shadow, and `prediction_quality.<...>` (`lead_error.h5s.x_m_p95`,
`nees.speed.mean`, `nis.in_band`) for a warner that publishes its predictions, and
`vs_unaided.<key>` against the run's unaided run (a run with a warner).
"""

from __future__ import annotations

from typing import Literal

from rlrws.core.registry import warner_names
from rlrws.messages.prediction import PREDICTION_HORIZONS_S

RUN_METRICS = (
    "schema",
    "scenario",
    "warner",
    "driver",
    "mode",
    "seed",
    "steps",
    "duration_s",
    "red_light_violation",
    "collision",
    "stopped_before_bar",
    "stop_gap_m",
    "peak_decel_mps2",
    "peak_jerk_mps3",
    "min_time_headway_s",
    "min_ttc_s",
    "has_lead",
    "first_yellow_t_s",
    "first_warning_lead_s",
    "warning_age_ms_p99",
    "late_warnings",
)
"""The top-level metrics of the run's own trajectory and verdict (the warning's age is taken
at the driver, so it is the driving warner's alone)."""
SUMMARY_METRICS = (
    "warning_count",
    "warning_max",
    "warning_color_changes",
    "first_warning_t_s",
    "first_spat_t_s",
    "first_warning_after_spat_s",
    "spat_age_ms_p50",
)
"""The warning metrics of a warner's decisions alone: the run's, and each shadow's."""
TIMING_KEYS = ("cycle_ms_p50", "cycle_ms_p99", "deadline_misses")
"""Compute-time metrics: null in lockstep (see `hil.judge.metrics`)."""
QUALITY_METRICS = (
    "stop_needed",
    "missed",
    "lead_time_s",
    "nuisance_s",
    "accel_advice_when_stop_needed_s",
    "false_green_s",
    "green_at_red_s",
    "flip_flops",
    "degraded_share",
    "warn_after_spat_s",
)
"""The scores under `warning_quality` (`hil.judge.quality.warning_quality` and
warn_after_spat_s)."""
FAULT_OUTCOME_METRICS = (
    "kind",
    "target",
    "start_s",
    "end_s",
    "detected",
    "degraded_at_start",
    "time_to_degraded_s",
    "recovered_after_s",
    "false_green_s",
    "green_at_red_s",
    "accel_advice_when_stop_needed_s",
    "nuisance_s",
)
"""The keys of one entry of a run's `faults` list (`hil.judge.fault_outcomes.fault_outcomes`): what
an acceptance plan's fault requirement names as `fault.<key>`."""
SURROGATE_METRICS = ("ttc_min_s", "drac_max_mps2", "ttc_exposure_s", "dilemma_at_yellow")
"""The measures under `surrogate_safety` (`hil.judge.surrogate.surrogate_measures`): of the
run's own trajectory, so a shadow has none."""
VS_UNAIDED_METRICS = (
    "red_light_violation",
    "collision",
    "peak_decel_mps2",
    "min_ttc_s",
    "dilemma_s",
    "verdict",
    "worse",
)
"""The keys of a warner run's `vs_unaided` (`hil.judge.vs_unaided.compare`) a check may name
as `vs_unaided.<key>`: the differences from its unaided run (a violation or a collision as
+1, 0 or -1), the verdict (text) and whether it is `worse`."""
QUALITY = "warning_quality"
SURROGATE = "surrogate_safety"
SHADOWS = "shadows"
VS_UNAIDED = "vs_unaided"
BOOLEAN_METRICS = frozenset(
    {
        "red_light_violation",
        "collision",
        "stopped_before_bar",
        "has_lead",
        f"{QUALITY}.stop_needed",
        f"{QUALITY}.missed",
        f"{SURROGATE}.dilemma_at_yellow",
        "acceptance.passed",
        "fault.detected",
        "fault.degraded_at_start",
        f"{VS_UNAIDED}.worse",
    }
)
"""The metrics that are true or false (a shadow's `shadows.<warner>.<name>` too): a check on
one takes a true or false limit and == or !=, so `collision <= 0.5` is refused at load
instead of comparing a boolean with a number."""
TEXT_METRICS = frozenset(
    {
        "schema",
        "scenario",
        "warner",
        "driver",
        "mode",
        "fault.kind",
        "fault.target",
        f"{VS_UNAIDED}.verdict",
    }
)
"""The metrics that name the run rather than measure it: no check compares them."""
MetricKind = Literal["boolean", "number", "text"]
PREDICTION_QUALITY = "prediction_quality"
"""What the warner believed against the truth (`hil.judge.prediction_quality`): only in the
metrics of a run whose warner published its predictions."""
PREDICTION_COUNTS = ("samples", "with_lead", "with_estimate")
LEAD_ERROR_KEYS = ("n", "x_m_p50", "x_m_p95", "v_mps_p50", "v_mps_p95")
"""The scores of one horizon under `prediction_quality.lead_error.h<seconds>s`."""
CONSISTENCY_KEYS = (
    "samples",
    "dof_mean",
    "mean",
    "band_low",
    "band_high",
    "in_band",
    "per_dof_mean",
    "share_in_band",
)
"""The keys of a NEES or NIS summary (`prediction_quality.nis`, `.nees.<part>`)."""
NEES_PARTS = ("joint", "density", "speed")


def horizon_key(h_s: float) -> str:
    """The key of horizon `h_s` under `prediction_quality.lead_error`: `h5s` for 5 s."""
    return f"h{h_s:g}s"


def _of_prediction(parts: list[str]) -> bool:
    """A score under `prediction_quality`."""
    match parts:
        case [count]:
            return count in PREDICTION_COUNTS
        case ["lead_error", horizon, key]:
            horizons = {horizon_key(h) for h in PREDICTION_HORIZONS_S}
            return horizon in horizons and key in LEAD_ERROR_KEYS
        case ["nees", part, key]:
            return part in NEES_PARTS and key in CONSISTENCY_KEYS
        case ["nis", key]:
            return key in CONSISTENCY_KEYS
    return False


def _of_decisions(parts: list[str]) -> bool:
    """A summary metric or a quality score of one warner's decisions."""
    if len(parts) == 1:
        return parts[0] in SUMMARY_METRICS
    return len(parts) == 2 and parts[0] == QUALITY and parts[1] in QUALITY_METRICS


def is_metric_name(dotted: str) -> bool:
    """Whether `dotted` names a metric `metrics.json` can hold."""
    parts = dotted.split(".")
    if len(parts) == 1 and parts[0] in (*RUN_METRICS, *TIMING_KEYS):
        return True
    if parts[0] == SURROGATE:
        return len(parts) == 2 and parts[1] in SURROGATE_METRICS
    if parts[0] == VS_UNAIDED:
        return len(parts) == 2 and parts[1] in VS_UNAIDED_METRICS
    if parts[0] == PREDICTION_QUALITY:
        return _of_prediction(parts[1:])
    if parts[0] == SHADOWS:
        return len(parts) >= 3 and parts[1] in warner_names() and _of_decisions(parts[2:])
    return _of_decisions(parts)


def metric_kind(dotted: str) -> MetricKind | None:
    """What a metric's value is (null aside): `boolean`, `text`, `number`; None for a name
    this module does not know (a misspelt one, or a replay's metric)."""
    parts = dotted.split(".")
    own = ".".join(parts[2:]) if parts[0] == SHADOWS and len(parts) >= 3 else dotted
    if own in BOOLEAN_METRICS or (parts[0] == PREDICTION_QUALITY and parts[-1] == "in_band"):
        return "boolean"
    if own in TEXT_METRICS:
        return "text"
    head, _, key = dotted.partition(".")
    if is_metric_name(dotted) or (head == "fault" and key in FAULT_OUTCOME_METRICS):
        return "number"
    return None


UNIT_SUFFIXES = {
    "s": "s",
    "ms": "ms",
    "m": "m",
    "mps": "m/s",
    "mps2": "m/s²",
    "mps3": "m/s³",
}
"""A metric's unit from its name's unit suffix (the project names units: `stop_gap_m`,
`warning_age_ms_p99`, `lead_error.h5s.v_mps_p95`), a percentile's `_p<n>` after it."""
UNITS = {"warning_max": "u"}
"""The units no suffix names: the warning value u (-20..100, the warner's output). Counts,
shares (0..1), booleans and texts have none."""


def metric_unit(dotted: str) -> str:
    """The unit of metric `dotted` (its last part's suffix, `UNIT_SUFFIXES`, or `UNITS`);
    "" for a count, a boolean or a text."""
    last = dotted.rsplit(".", 1)[-1]
    if last in UNITS:
        return UNITS[last]
    parts = last.split("_")
    if len(parts) > 2 and parts[-1][:1] == "p" and parts[-1][1:].isdigit():
        parts = parts[:-1]
    return UNIT_SUFFIXES.get(parts[-1], "") if len(parts) > 1 else ""


ACRONYMS = {"ttc": "TTC", "drac": "DRAC", "spat": "SPaT", "nees": "NEES", "nis": "NIS"}
"""The words of metric names a reader knows in capitals."""


def metric_label(dotted: str) -> str:
    """A metric's (or a factor's) name for a reader: its parts without the unit suffix,
    spaces for underscores, the unit in brackets (`stop_gap_m` is `stop gap (m)`,
    `link.latency_s` is `link latency (s)`)."""
    unit = metric_unit(dotted)
    parts = dotted.split(".")
    last = parts[-1]
    if unit and last not in UNITS:
        words = last.split("_")
        percentile = words[-1] if words[-1][:1] == "p" and words[-1][1:].isdigit() else None
        words = words[:-2] + [percentile] if percentile else words[:-1]
        last = "_".join(words)
    words = " ".join([*parts[:-1], last]).replace("_", " ").split(" ")
    text = " ".join(ACRONYMS.get(w, w) for w in words)
    return f"{text} ({unit})" if unit else text
