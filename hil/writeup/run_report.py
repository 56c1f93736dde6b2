"""A run written up next to its trajectory: metrics.json (with acceptance), timing.json,
warnings.csv (each decision with its need), the shadow warners' decisions, the run's own
four-panel figure and its report for a reader: report.html, with the player of what the
driver saw (player.json, `hil.writeup.player`)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from hil.judge.decisions import write_decisions
from hil.judge.fault_outcomes import fault_outcomes
from hil.judge.metrics import (
    MetricsSettings,
    RunInfo,
    compute_metrics,
    compute_timing,
    evaluate_acceptance,
    shadow_metrics,
    shown_rows,
    write_json,
)
from hil.judge.oracle import OracleResult
from hil.judge.prediction_quality import TruthTrack, lead_error_samples, prediction_quality
from hil.judge.vs_unaided import Unaided, compare, outcome_of
from hil.scenarios.metric_names import PREDICTION_QUALITY, metric_label
from hil.scenarios.model import Check
from hil.sim.trajectory import TrajectoryRow, read_trajectory
from hil.sim.warning import ReceivedWarning
from hil.suite.matrix import PROPOSED
from hil.suite.targets import with_unit
from hil.writeup.figures import FigureSeries, plot_four_panel
from hil.writeup.pages import render
from hil.writeup.player import write_player
from hil.writeup.run_folder import (
    PLAYER_FILE,
    RUN_FIGURE,
    RUN_FILE,
    RUN_REPORT,
    SHADOW_DIR,
    TRAJECTORY_FILE,
)
from hil.writeup.suite_report import RUN_COLUMNS
from rlrws.messages.faults import FaultSpec
from rlrws.messages.prediction import PredictionMessage

SHADOW_COLORS = ("tab:orange", "tab:green", "tab:pink", "tab:gray", "tab:olive", "tab:cyan")


def finish_run(
    out_dir: Path,
    rows: Sequence[TrajectoryRow],
    warnings: Sequence[ReceivedWarning],
    verdict: OracleResult,
    info: RunInfo,
    checks: Sequence[Check],
    settings: MetricsSettings | None = None,
    placement: Mapping[str, Any] | None = None,
    shadows: Mapping[str, Sequence[ReceivedWarning]] | None = None,
    warning_ages_s: Sequence[float | None] | None = None,
    faults: Sequence[FaultSpec] = (),
    figure: bool = True,
    unaided: Unaided | None = None,
    predictions: Sequence[PredictionMessage] = (),
    truths: TruthTrack | None = None,
) -> dict[str, Any]:
    """Write up one run next to its trajectory.csv: metrics.json (with acceptance),
    warnings.csv (each decision with its need, `hil.judge.decisions`), timing.json (with the CPU
    `placement`, `DutCore.summary`, if given) and the run's own four-panel figure.png.
    Each shadow warner gets `shadow/<name>/warnings.csv`, its metrics along this trajectory
    under `shadows.<name>` in metrics.json and its warning in the figure's last panel.
    `warning_ages_s`: the warning's age at each step the driver acted (`compute_metrics`).
    A run with faults gets each fault's outcome under `faults` (`hil.judge.fault_outcomes`).
    `figure` False: no figure.png (`draw_run_figure` draws it later from the files), and no
    report.html and player.json either: the reader's files, which a campaign's thousands of
    points do without (`write_run_page` writes them when the figure is).
    `unaided`: the paired unaided run; metrics.json gets `vs_unaided` against it
    (`hil.judge.vs_unaided.compare`).
    `predictions` (the warner's, beside its warnings) scored against `truths` (SUMO's, every
    step) give `prediction_quality` in metrics.json and the figure's fifth panel
    (`hil.judge.prediction_quality`); a run without any has neither.
    Returns the metrics."""
    shadows = shadows or {}
    metrics = compute_metrics(rows, warnings, verdict, info, settings, warning_ages_s)
    scored = predictions and truths is not None
    if scored:
        metrics[PREDICTION_QUALITY] = prediction_quality(predictions, truths)
    if faults:
        quality = (settings or MetricsSettings()).quality
        metrics["faults"] = fault_outcomes(faults, rows, warnings, verdict, quality)
    if shadows:
        metrics["shadows"] = {
            name: shadow_metrics(rows, records, verdict, settings)
            for name, records in shadows.items()
        }
    if unaided is not None:
        metrics["vs_unaided"] = compare(outcome_of(metrics, rows, verdict), unaided)
    metrics["acceptance"] = evaluate_acceptance(metrics, checks)
    write_json(out_dir / "metrics.json", metrics)
    timing = compute_timing(warnings, settings)
    if placement is not None:
        timing["cpu_placement"] = dict(placement)
    write_json(out_dir / "timing.json", timing)
    write_decisions(out_dir / "warnings.csv", warnings, verdict.needs)
    series = [_run_series(rows, info)]
    for (name, records), color in zip(shadows.items(), SHADOW_COLORS, strict=False):
        write_decisions(out_dir / SHADOW_DIR / name / "warnings.csv", records, verdict.needs)
        if figure:
            shown = shown_rows(rows, sorted(records, key=lambda w: w.t_s))
            series.append(FigureSeries(f"shadow {name}", shown, color, kinematics=False))
    if figure:
        errors = _prediction_errors(predictions, truths) if scored else None
        plot_four_panel(series, out_dir / RUN_FIGURE, _run_title(info), errors)
        write_run_page(out_dir, metrics, warnings, rows)
    return metrics


REPORT_LINKS = (
    RUN_FIGURE,
    "metrics.json",
    "warnings.csv",
    "timing.json",
    PLAYER_FILE,
    "recording.mcap",
)
"""The run's files its report links to, where they exist when it is written; and
trajectory.csv and run.json, which the run completes as it ends (a run that does not end
keeps no report)."""


def write_run_page(
    out_dir: Path,
    metrics: Mapping[str, Any],
    warnings: Sequence[ReceivedWarning],
    rows: Sequence[TrajectoryRow],
) -> Path:
    """The run's player.json and report.html: its verdict, the player of what the driver saw,
    its acceptance checks and key metrics (`RUN_COLUMNS`, as in the suite's report), links to
    its files. A few kB, from what the write-up holds already."""
    data = write_player(out_dir, warnings, rows)
    passed = bool(metrics.get("acceptance", {}).get("passed"))
    page = render(
        "run_report.html",
        m=metrics,
        verdict="PASS" if passed else "FAIL",
        title=f"{metrics['warner']} warnings, as the {metrics['driver']} driver saw them",
        data=data,
        key_metrics=[
            (metric_label(key), with_unit(metrics.get(key), key)) for key, _ in RUN_COLUMNS
        ],
        figure=RUN_FIGURE if (out_dir / RUN_FIGURE).is_file() else None,
        files=[
            *(name for name in REPORT_LINKS if (out_dir / name).is_file()),
            TRAJECTORY_FILE,
            RUN_FILE,
        ],
    )
    path = out_dir / RUN_REPORT
    path.write_text(page, encoding="utf-8")
    return path


def _prediction_errors(
    predictions: Sequence[PredictionMessage], truths: TruthTrack
) -> dict[str, list[tuple[float, float]]]:
    """The figure's lead prediction errors: by horizon, (t0_s, |position error| m)."""
    samples = lead_error_samples(sorted(predictions, key=lambda p: p.t_s), truths)
    return {f"{h:g} s ahead": [(t, dx) for t, dx, _ in points] for h, points in samples.items()}


def _run_series(rows: Sequence[TrajectoryRow], info: RunInfo) -> FigureSeries:
    return FigureSeries(f"{info.warner}, {info.driver}", rows, PROPOSED.color, show_lead=True)


def _run_title(info: RunInfo) -> str:
    return f"{info.scenario} ({info.warner}, {info.driver}, {info.mode})"


def draw_run_figure(run_dir: Path, info: RunInfo) -> Path:
    """A finished run's figure.png from its trajectory.csv, as `finish_run` draws it (less
    the shadow warners'): for runs written up with `figure=False`. TrajectoryFormatError if
    the trajectory is missing or unreadable."""
    rows = read_trajectory(run_dir / TRAJECTORY_FILE)
    return plot_four_panel([_run_series(rows, info)], run_dir / RUN_FIGURE, _run_title(info))
