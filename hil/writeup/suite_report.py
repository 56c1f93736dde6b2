"""A suite's outcomes and the paper's reproduction targets (`hil.suite.targets`), written five
ways: `suite.json`, `report.md` (with each scenario's four-panel figure), `report.html` (the
targets, the runs and the player of what the driver saw in each run with a warner), JUnit XML
(one testcase per run and per target) and summary tables on the terminal.
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from rich import box
from rich.console import Console
from rich.table import Table

from hil.judge.metrics import dumps_json, lookup_metric
from hil.scenarios.driver_params import ResponseParams
from hil.scenarios.metric_names import metric_label
from hil.sim.trajectory import TrajectoryFormatError, read_trajectory
from hil.suite.matrix import BASELINE, PROPOSED, PROPOSED_PAPER, RunOutcome, wide_console
from hil.suite.repro import run_command, suite_command
from hil.suite.targets import (
    ReproductionSettings,
    TargetResult,
    evaluate_targets,
    format_value,
)
from hil.writeup.figures import FigureSeries, plot_four_panel
from hil.writeup.junit import REPRO, JunitCase, JunitSuite, check_lines, error_detail
from hil.writeup.junit import write_junit as write_junit_file
from hil.writeup.pages import render
from hil.writeup.player import read_player
from hil.writeup.run_folder import RUN_FILE

SUITE_SCHEMA = "rlrws-hil/suite/1"


RUN_COLUMNS: tuple[tuple[str, str], ...] = (
    ("red_light_violation", "violation"),
    ("collision", "collision"),
    ("stopped_before_bar", "stopped"),
    ("stop_gap_m", "stop gap m"),
    ("peak_decel_mps2", "peak decel m/s²"),
    ("peak_jerk_mps3", "peak jerk m/s³"),
    ("min_time_headway_s", "min headway s"),
    ("min_ttc_s", "min TTC s"),
    ("warning_max", "warning max"),
    ("first_warning_t_s", "first warning s"),
)


QUALITY_COLUMNS: tuple[tuple[str, str], ...] = (
    ("warning_quality.stop_needed", "stop needed"),
    ("warning_quality.missed", "missed"),
    ("warning_quality.lead_time_s", "lead time s"),
    ("warning_quality.nuisance_s", "nuisance s"),
    ("warning_quality.accel_advice_when_stop_needed_s", "accel advice s"),
    ("warning_quality.false_green_s", "false green s"),
    ("warning_quality.green_at_red_s", "green at red s"),
    ("warning_quality.flip_flops", "flip-flops"),
    ("warning_quality.warn_after_spat_s", "warn after SPaT s"),
    ("warning_quality.degraded_share", "degraded share"),
)
"""The warning-quality scores (docs/oracle.md) of a run, as the report's second table."""


SURROGATE_COLUMNS: tuple[tuple[str, str], ...] = (
    ("surrogate_safety.ttc_min_s", "min TTC s"),
    ("surrogate_safety.drac_max_mps2", "max DRAC m/s²"),
    ("surrogate_safety.ttc_exposure_s", "TTC < 1.5 s for s"),
    ("surrogate_safety.dilemma_at_yellow", "in dilemma zone at yellow"),
)
"""The surrogate safety measures (docs/oracle.md) of a run, as the report's third table."""
BELIEVED_COLUMNS: tuple[tuple[str, str], ...] = (
    ("prediction_quality.lead_error.h1s.x_m_p50", "lead err 1 s p50 m"),
    ("prediction_quality.lead_error.h5s.x_m_p50", "lead err 5 s p50 m"),
    ("prediction_quality.lead_error.h5s.x_m_p95", "lead err 5 s p95 m"),
    ("prediction_quality.lead_error.h10s.x_m_p95", "lead err 10 s p95 m"),
    ("prediction_quality.nees.speed.per_dof_mean", "NEES speed /dof"),
    ("prediction_quality.nees.speed.in_band", "NEES speed in band"),
    ("prediction_quality.nees.density.per_dof_mean", "NEES density /dof"),
    ("prediction_quality.nis.per_dof_mean", "NIS /dof"),
    ("prediction_quality.nis.in_band", "NIS in band"),
)
"""What the warner believed against SUMO's truth (`hil.judge.prediction_quality`), for the runs
whose warner published its predictions, as the report's fourth table."""


def _believed(outcomes: Sequence[RunOutcome]) -> list[str]:
    """The third table: the runs with a `prediction_quality` (none: no section)."""
    scored = [o for o in outcomes if o.metrics and "prediction_quality" in o.metrics]
    if not scored:
        return []
    return [
        "## What the warner believed",
        "",
        "The predictions the warner published beside its warnings against SUMO's truth",
        "(`hil.judge.prediction_quality`): the lead's position error at a horizon, and the",
        "filter's NEES (speeds, densities of the cells before the bar) and NIS per degree of",
        "freedom (1 for a consistent filter), and whether their mean is in the 95 % chi-square",
        "band.",
        "",
        *_md_table(
            _run_headers(BELIEVED_COLUMNS),
            [_run_cells(o, [k for k, _ in BELIEVED_COLUMNS]) for o in scored],
        ),
        "",
    ]


TERMINAL_COLUMNS: tuple[tuple[str, str], ...] = (
    ("red_light_violation", "viol"),
    ("collision", "coll"),
    ("stop_gap_m", "gap m"),
    ("peak_decel_mps2", "decel"),
    ("min_time_headway_s", "hdwy s"),
    ("first_warning_t_s", "warn s"),
)


def _run_cells(o: RunOutcome, keys: Sequence[str]) -> list[str]:
    m = o.metrics or {}
    result = "PASS" if o.passed else "FAIL"
    driver = m.get("driver", o.spec.variant.driver or "scenario's")
    head = [o.spec.scenario, o.spec.variant.name, o.spec.variant.warner, str(driver), result]
    return head + [format_value(lookup_metric(m, key)[1]) for key in keys]


def _run_headers(columns: Sequence[tuple[str, str]]) -> list[str]:
    return ["scenario", "variant", "warner", "driver", "result", *(h for _, h in columns)]


def _baseline_both_ways(outcomes: Sequence[RunOutcome]) -> list[str]:
    """The report's table of the baseline's first warning in its own closed loop and as a
    shadow of the proposed warner, per scenario that has both ([] if none has)."""
    own = {o.spec.scenario: o.metrics for o in outcomes if o.spec.variant.name == BASELINE.name}
    rows = []
    for o in outcomes:
        shadow = ((o.metrics or {}).get("shadows") or {}).get(BASELINE.warner)
        mine = own.get(o.spec.scenario)
        if o.spec.variant.name != PROPOSED.name or shadow is None or not mine:
            continue
        rows.append(
            [
                o.spec.scenario,
                format_value(mine.get("first_warning_t_s")),
                format_value(mine.get("peak_decel_mps2")),
                format_value(shadow.get("first_warning_t_s")),
                format_value(o.metrics.get("first_warning_t_s") if o.metrics else None),
                format_value(lookup_metric(shadow, "warning_quality.nuisance_s")[1]),
                format_value(lookup_metric(shadow, "warning_quality.green_at_red_s")[1]),
            ]
        )
    if not rows:
        return []
    decel = ResponseParams.model_fields["baseline_decel_mps2"].default
    return [
        "## The baseline both ways",
        "",
        "In its own closed loop the baseline warns with a step and its assumed driver, once",
        f"warned, brakes at a fixed {decel:g} m/s² (more if warned too late for that), so its",
        "run's kinematics are that driver's, not the paper's. As a shadow it runs beside the",
        "proposed warner on the same inputs, along the proposed warner's trajectory, and is",
        "never shown (the paper's comparison: it activates after the ego has begun to slow).",
        "",
        *_md_table(
            (
                "scenario",
                "own loop: first warning s",
                "own loop: peak decel m/s²",
                "as a shadow: first warning s",
                "proposed: first warning s",
                "as a shadow: nuisance s",
                "as a shadow: green at red s",
            ),
            rows,
        ),
        "",
    ]


def _md_table(headers: Sequence[str], rows: Sequence[Sequence[str]]) -> list[str]:
    def line(cells: Sequence[str]) -> str:
        return "| " + " | ".join(c.replace("|", "\\|") for c in cells) + " |"

    return [line(headers), line(["---"] * len(headers)), *(line(r) for r in rows)]


def _targets_table(targets: Sequence[TargetResult]) -> list[str]:
    return _md_table(
        ("target", "value", "limit", "result", "detail"),
        [(t.name, t.value, t.limit, "PASS" if t.passed else "FAIL", t.detail) for t in targets],
    )


def _paper_formulation(outcomes: Sequence[RunOutcome]) -> list[str]:
    """The reproduction targets again, judged on the proposed warner without this project's
    tuning (`PROPOSED_PAPER`), when the suite ran it: reported, not gating."""
    if not any(o.spec.variant.name == PROPOSED_PAPER.name for o in outcomes):
        return []
    targets = evaluate_targets(outcomes, ReproductionSettings(proposed=PROPOSED_PAPER.name))
    return [
        "## The same targets with the paper's formulation",
        "",
        "The proposed warner without this project's tuning of what the paper leaves open "
        "(`hil.suite.matrix.PAPER_FORMULATION`: v_ref braking 1.0 m/s², jerk weight 0.005, no "
        "lead-speed cap, no warning floor; the paper gives no values for the first two and "
        "has neither of the others). Reported, not gating.",
        "",
        *_targets_table(targets),
        "",
    ]


def render_markdown(
    outcomes: Sequence[RunOutcome],
    targets: Sequence[TargetResult],
    figures: Mapping[str, Path],
    report_dir: Path,
) -> str:
    """The report's text; figure links are relative to `report_dir`."""
    failed_runs = [o for o in outcomes if not o.passed]
    met = sum(t.passed for t in targets)
    passed = not failed_runs and met == len(targets)
    modes = sorted({o.spec.mode for o in outcomes})
    seeds = sorted(
        {"each scenario's" if o.spec.seed is None else str(o.spec.seed) for o in outcomes}
    )
    lines = [
        "# RLRWS HIL suite report",
        "",
        f"**{'PASS' if passed else 'FAIL'}**: {len(outcomes)} runs, {len(failed_runs)} failed; "
        f"{met} of {len(targets)} reproduction targets met. "
        f"Mode {', '.join(modes) or '–'}, seed {', '.join(seeds) or '–'}.",
        "",
        "## Reproduction targets",
        "",
        *_targets_table(targets),
        "",
        *_paper_formulation(outcomes),
        "## Runs",
        "",
        "A comparison variant (baseline, SUMO default) passes when it completes; the proposed",
        "warner's runs must also pass their scenario's acceptance checks.",
        "",
        *_md_table(
            _run_headers(RUN_COLUMNS),
            [_run_cells(o, [k for k, _ in RUN_COLUMNS]) for o in outcomes],
        ),
        "",
        "## Warning quality",
        "",
        "Every warning the driver was shown, scored against the ground truth of need",
        "(`docs/oracle.md`): what a stop needed got, and what was shown when none was.",
        "",
        *_md_table(
            _run_headers(QUALITY_COLUMNS),
            [_run_cells(o, [k for k, _ in QUALITY_COLUMNS]) for o in outcomes if o.metrics],
        ),
        "",
        "## Surrogate safety",
        "",
        "How close each run came to a crash or a red light violation, on traffic safety's",
        "scales (`docs/oracle.md`): time to collision with the lead, the deceleration that",
        "would have avoided it, the time spent with TTC below 1.5 s, and whether the ego was",
        "in the dilemma zone when its light turned yellow; – where the measure is undefined",
        "(no lead closing in, no yellow onset).",
        "",
        *_md_table(
            _run_headers(SURROGATE_COLUMNS),
            [_run_cells(o, [k for k, _ in SURROGATE_COLUMNS]) for o in outcomes if o.metrics],
        ),
        "",
        *_believed(outcomes),
        *_baseline_both_ways(outcomes),
    ]
    if failed_runs:
        lines += ["## Failures", ""]
        lines += [
            f"- {o.spec.scenario} / {o.spec.variant.name}: {o.failure()}" for o in failed_runs
        ]
        lines.append("")
    if figures:
        lines += ["## Figures", ""]
        for scenario, path in figures.items():
            rel = path.relative_to(report_dir) if path.is_relative_to(report_dir) else path
            lines += [f"### {scenario}", "", f"![{scenario}]({rel.as_posix()})", ""]
    return "\n".join(lines)


def write_markdown(
    path: Path,
    outcomes: Sequence[RunOutcome],
    targets: Sequence[TargetResult],
    figures: Mapping[str, Path],
) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(render_markdown(outcomes, targets, figures, path.parent), encoding="utf-8")
    return path


def _players(outcomes: Sequence[RunOutcome]) -> list[dict[str, Any]]:
    """The player of each run that showed the driver warnings (its `player.json`); a run whose
    player.json does not read gets the reason instead."""
    players = []
    for o in outcomes:
        try:
            data, error = read_player(o.spec.out_dir), None
        except ValueError as err:
            data, error = None, str(err)
        if error is None and (data is None or not data["warnings"]["t_s"]):
            continue
        v = o.spec.variant
        driver = (o.metrics or {}).get("driver", v.driver or "scenario's")
        players.append(
            {
                "key": f"{o.spec.scenario}-{v.name}",
                "title": f"{o.spec.scenario} / {v.name} ({v.warner}, {driver} driver)",
                "data": data,
                "error": error,
            }
        )
    return players


def write_html(
    path: Path,
    outcomes: Sequence[RunOutcome],
    targets: Sequence[TargetResult],
    figures: Mapping[str, Path] | None = None,
) -> Path:
    """The suite's report.html (`templates/suite_report.html`): verdict, targets, runs, the
    players and each scenario's figure (`figures`, files beside the report, as report.md)."""
    report_dir = path.parent
    failed = sum(not o.passed for o in outcomes)
    met = sum(t.passed for t in targets)
    page = render(
        "suite_report.html",
        verdict="PASS" if failed == 0 and met == len(targets) else "FAIL",
        failed=failed,
        met=met,
        targets=targets,
        run_headers=[*_run_headers(()), *(metric_label(key) for key, _ in RUN_COLUMNS)],
        result_column=_run_headers(()).index("result"),
        runs=[_run_cells(o, [k for k, _ in RUN_COLUMNS]) for o in outcomes],
        players=_players(outcomes),
        figures=[
            (name, (f.relative_to(report_dir) if f.is_relative_to(report_dir) else f).as_posix())
            for name, f in (figures or {}).items()
        ],
    )
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(page, encoding="utf-8")
    return path


def _seed(o: RunOutcome) -> int | None:
    """The run's seed: the suite's, or the scenario's own as the run's run.json records it."""
    if o.spec.seed is not None:
        return o.spec.seed
    try:
        return json.loads((o.spec.out_dir / RUN_FILE).read_text(encoding="utf-8")).get("seed")
    except (OSError, ValueError):
        return None


def _repro(o: RunOutcome, seed: int | None) -> str:
    """The command that re-runs the run: `rlrws-hil run`, or for a variant with warner
    settings of its own (which `run` cannot set) its scenario's part of the suite."""
    v = o.spec.variant
    if v.warner_settings:
        return suite_command(o.spec.scenario, seed=seed, mode=o.spec.mode)
    return run_command(
        o.spec.scenario,
        warner=v.warner,
        driver=v.driver,
        seed=seed,
        mode=o.spec.mode,
        shadows=v.shadows,
    )


def _run_case(o: RunOutcome) -> JunitCase:
    """A run: an error if it did not run to the end, a failure if a gating variant failed its
    checks."""
    v = o.spec.variant
    seed = _seed(o)
    properties = {
        "seed": "the scenario's" if seed is None else str(seed),
        REPRO: _repro(o, seed),
        "warner": v.warner,
        "driver": str((o.metrics or {}).get("driver", v.driver or "the scenario's")),
        "mode": o.spec.mode,
        "folder": str(o.spec.out_dir),
    }
    where = (f"runs.{o.spec.scenario}", f"{o.spec.scenario} / {v.name}")
    reason = o.failure()
    if reason is None:
        return JunitCase(*where, "passed", o.wall_s, properties=properties)
    if not o.ok:
        detail = error_detail(o.spec.out_dir, reason)
        return JunitCase(*where, "error", o.wall_s, reason, detail, properties)
    checks = (o.metrics or {}).get("acceptance", {}).get("checks", [])
    detail = "\n".join(check_lines(checks))
    return JunitCase(*where, "failed", o.wall_s, reason, detail, properties)


def _target_case(t: TargetResult) -> JunitCase:
    """A reproduction target: judged from the runs' metrics, no time of its own."""
    if t.passed:
        return JunitCase("targets", t.name, "passed", 0.0)
    message = f"{t.value} (limit {t.limit}) {t.detail}".strip()
    return JunitCase("targets", t.name, "failed", 0.0, message, message)


def junit_suites(
    outcomes: Sequence[RunOutcome], targets: Sequence[TargetResult]
) -> list[JunitSuite]:
    """A `runs` suite (one case per run) and a `targets` suite (one per target)."""
    return [
        JunitSuite("runs", [_run_case(o) for o in outcomes]),
        JunitSuite("targets", [_target_case(t) for t in targets]),
    ]


def write_junit(
    path: Path, outcomes: Sequence[RunOutcome], targets: Sequence[TargetResult]
) -> Path:
    return write_junit_file(path, "rlrws-hil suite", junit_suites(outcomes, targets))


def print_summary(
    console: Console, outcomes: Sequence[RunOutcome], targets: Sequence[TargetResult]
) -> None:
    """The terminal view: the runs table, the targets table, one verdict line."""
    runs = Table(title="runs", box=box.SIMPLE, padding=(0, 1), pad_edge=False)
    for header in _run_headers(TERMINAL_COLUMNS):
        runs.add_column(header, no_wrap=True)
    keys = [k for k, _ in TERMINAL_COLUMNS]
    for o in outcomes:
        runs.add_row(*_run_cells(o, keys), style=None if o.passed else "red")
    console.print(runs)
    table = Table(title="reproduction targets", box=box.SIMPLE, padding=(0, 1), pad_edge=False)
    for header in ("target", "value", "limit", "result"):
        table.add_column(header, overflow="fold")
    for t in targets:
        table.add_row(t.name, t.value, t.limit, "PASS" if t.passed else "FAIL",
                      style=None if t.passed else "red")  # fmt: skip
    console.print(table)
    failed = sum(not o.passed for o in outcomes)
    met = sum(t.passed for t in targets)
    ok = failed == 0 and met == len(targets)
    console.print(
        f"[{'green' if ok else 'red'}]suite {'PASS' if ok else 'FAIL'}[/]: {len(outcomes)} runs, "
        f"{failed} failed; {met}/{len(targets)} reproduction targets met"
    )


@dataclass(frozen=True, slots=True)
class SuiteResult:
    outcomes: tuple[RunOutcome, ...]
    targets: tuple[TargetResult, ...]
    figures: Mapping[str, Path] = field(default_factory=dict)
    report_path: Path | None = None

    @property
    def passed(self) -> bool:
        return all(o.passed for o in self.outcomes) and all(t.passed for t in self.targets)


def draw_scenario_figure(scenario: str, outcomes: Sequence[RunOutcome], out_path: Path) -> Path:
    """The scenario's four-panel figure from its runs' trajectory files (missing ones skipped)."""
    series: list[FigureSeries] = []
    for o in outcomes:
        if not (o.spec.variant.kinematics or o.spec.variant.warning):
            continue
        path = o.spec.out_dir / "trajectory.csv"
        try:
            rows = read_trajectory(path)
        except TrajectoryFormatError:
            continue
        v = o.spec.variant
        label = f"{v.name} ({v.warner}, {o.metrics.get('driver') if o.metrics else v.driver})"
        series.append(
            FigureSeries(label, rows, v.color, v.kinematics, v.warning, show_lead=v.gating)
        )
    return plot_four_panel(series, out_path, scenario)


def finish_suite(
    outcomes: Sequence[RunOutcome],
    out_dir: Path,
    *,
    junit_path: Path | None = None,
    console: Console | None = None,
    settings: ReproductionSettings | None = None,
) -> SuiteResult:
    """Figures, reproduction targets, suite.json, report.md, report.html, optional JUnit XML,
    summary."""
    figures: dict[str, Path] = {}
    for scenario in dict.fromkeys(o.spec.scenario for o in outcomes):
        runs = [o for o in outcomes if o.spec.scenario == scenario]
        try:
            figures[scenario] = draw_scenario_figure(
                scenario, runs, out_dir / scenario / "figure.png"
            )
        except ValueError:
            continue  # no run left a readable trajectory: the report says the runs failed
    targets = tuple(evaluate_targets(outcomes, settings))
    out_dir.mkdir(parents=True, exist_ok=True)
    summary = {
        "schema": SUITE_SCHEMA,
        "passed": all(o.passed for o in outcomes) and all(t.passed for t in targets),
        "runs": [o.to_json() for o in outcomes],
        "targets": [asdict(t) for t in targets],
    }
    (out_dir / "suite.json").write_text(dumps_json(summary), encoding="utf-8")
    report_path = write_markdown(out_dir / "report.md", outcomes, targets, figures)
    write_html(out_dir / "report.html", outcomes, targets, figures)
    if junit_path is not None:
        write_junit(junit_path, outcomes, targets)
    result = SuiteResult(tuple(outcomes), targets, figures, report_path)
    print_summary(console or wide_console(), outcomes, targets)
    return result
