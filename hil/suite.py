"""The HIL suite: every scenario with the proposed warner and its comparisons.

The suite is split so each part can run where it fits: `plan_suite` makes plain, picklable
`RunSpec`s; `execute_run` runs one through an injected `run_fn` (the rig's `run_scenario`,
or a worker's copy of it on a dask cluster later) and never raises; `finish_suite` reads the
outcomes back and draws the figures, judges the reproduction targets and writes the report.
`run_suite` strings them together sequentially with a progress bar.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Protocol

from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

from hil import report
from hil.figures import FigureSeries, plot_four_panel
from hil.metrics import Mode, dumps_json
from hil.trajectory import TrajectoryFormatError, read_trajectory

SUITE_SCHEMA = "rlrws-hil/suite/1"
SUMO_DEFAULT_DRIVER = "sumo-default"


class NamedScenario(Protocol):
    """What the suite needs of a scenario (hil.scenarios.Scenario): its name."""

    @property
    def name(self) -> str: ...


class RunResultLike(Protocol):
    """What the suite reads of the rig's RunResult."""

    @property
    def ok(self) -> bool: ...

    @property
    def error(self) -> str | None: ...

    @property
    def metrics(self) -> Mapping[str, Any]: ...

    @property
    def out_dir(self) -> Path: ...


RunFn = Callable[..., RunResultLike]
"""`run_fn(scenario, *, warner, driver, mode, seed, out_dir) -> RunResult` (hil.rig)."""


@dataclass(frozen=True, slots=True)
class Variant:
    """One column of the matrix: which warner and driver, and how it appears in the figure.

    `driver` None keeps the scenario's own driver. `gating` variants must pass their
    acceptance checks for the suite to pass; comparison variants only have to complete.
    """

    name: str
    warner: str
    driver: str | None
    color: str
    kinematics: bool
    warning: bool
    gating: bool


PROPOSED = Variant("proposed", "rlrws", None, "tab:blue", True, True, gating=True)
BASELINE = Variant("baseline", "baseline", None, "tab:orange", False, True, gating=False)
SUMO_DEFAULT = Variant(
    "sumo-default", "none", SUMO_DEFAULT_DRIVER, "tab:purple", True, False, gating=False
)
SUITE_VARIANTS = (PROPOSED, BASELINE, SUMO_DEFAULT)


@dataclass(frozen=True, slots=True)
class RunSpec:
    """One run of the matrix, as plain data (so it can be shipped to a worker)."""

    scenario: str
    variant: Variant
    mode: Mode
    seed: int | None
    out_dir: Path


@dataclass(frozen=True, slots=True)
class RunOutcome:
    """What came of one run: its metrics (with acceptance) or the reason it failed."""

    spec: RunSpec
    ok: bool
    error: str | None
    metrics: Mapping[str, Any] | None

    @property
    def acceptance_passed(self) -> bool:
        acceptance = (self.metrics or {}).get("acceptance")
        return bool(acceptance and acceptance.get("passed"))

    @property
    def passed(self) -> bool:
        """Completed, and (for a gating variant) passed its acceptance checks."""
        return self.ok and (self.acceptance_passed or not self.spec.variant.gating)

    def failure(self) -> str | None:
        """Why this run fails the suite, None when it does not."""
        if not self.ok:
            return self.error or "the run failed without a reason"
        if self.passed:
            return None
        checks = (self.metrics or {}).get("acceptance", {}).get("checks", [])
        failed = [
            f"{c['name']} ({c['value']} {c.get('op', 'vs')} {c['limit']})"
            for c in checks
            if not c["passed"]
        ]
        return "acceptance failed: " + ("; ".join(failed) or "no acceptance in metrics")

    def to_json(self) -> dict[str, Any]:
        spec = asdict(self.spec)
        spec["out_dir"] = str(self.spec.out_dir)
        return {"spec": spec, "ok": self.ok, "error": self.error, "metrics": self.metrics}


@dataclass(frozen=True, slots=True)
class SuiteResult:
    outcomes: tuple[RunOutcome, ...]
    targets: tuple[report.TargetResult, ...]
    figures: Mapping[str, Path] = field(default_factory=dict)
    report_path: Path | None = None

    @property
    def passed(self) -> bool:
        return all(o.passed for o in self.outcomes) and all(t.passed for t in self.targets)


def plan_suite(
    scenario_names: Sequence[str],
    out_dir: Path,
    *,
    mode: Mode = "lockstep",
    seed: int | None = None,
    variants: Sequence[Variant] = SUITE_VARIANTS,
) -> list[RunSpec]:
    """Every scenario with every variant, same seed within a scenario so runs compare."""
    return [
        RunSpec(name, variant, mode, seed, out_dir / name / variant.name)
        for name in scenario_names
        for variant in variants
    ]


def execute_run(spec: RunSpec, scenario: NamedScenario, run_fn: RunFn) -> RunOutcome:
    """Run one spec; an exception in the rig becomes a failed outcome with its reason."""
    try:
        result = run_fn(
            scenario,
            warner=spec.variant.warner,
            driver=spec.variant.driver,
            mode=spec.mode,
            seed=spec.seed,
            out_dir=spec.out_dir,
        )
    except Exception as exc:  # noqa: BLE001 - any rig failure is this run's failure
        return RunOutcome(spec, False, f"{type(exc).__name__}: {exc}", None)
    metrics = dict(result.metrics) if result.metrics else None
    return RunOutcome(spec, bool(result.ok), result.error, metrics)


def draw_scenario_figure(scenario: str, outcomes: Sequence[RunOutcome], out_path: Path) -> Path:
    """The scenario's four-panel figure from its runs' trajectory files (missing ones skipped)."""
    series: list[FigureSeries] = []
    for o in outcomes:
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
) -> SuiteResult:
    """Figures, reproduction targets, suite.json, report.md, optional JUnit XML, summary."""
    figures: dict[str, Path] = {}
    for scenario in dict.fromkeys(o.spec.scenario for o in outcomes):
        runs = [o for o in outcomes if o.spec.scenario == scenario]
        try:
            figures[scenario] = draw_scenario_figure(
                scenario, runs, out_dir / scenario / "figure.png"
            )
        except ValueError:
            continue  # no run left a readable trajectory: the report says the runs failed
    targets = tuple(report.evaluate_targets(outcomes))
    out_dir.mkdir(parents=True, exist_ok=True)
    summary = {
        "schema": SUITE_SCHEMA,
        "passed": all(o.passed for o in outcomes) and all(t.passed for t in targets),
        "runs": [o.to_json() for o in outcomes],
        "targets": [asdict(t) for t in targets],
    }
    (out_dir / "suite.json").write_text(dumps_json(summary), encoding="utf-8")
    report_path = report.write_markdown(out_dir / "report.md", outcomes, targets, figures)
    if junit_path is not None:
        report.write_junit(junit_path, outcomes, targets)
    result = SuiteResult(tuple(outcomes), targets, figures, report_path)
    report.print_summary(console or report.summary_console(), outcomes, targets)
    return result


def run_suite(
    scenarios: Sequence[NamedScenario],
    run_fn: RunFn,
    out_dir: Path,
    *,
    mode: Mode = "lockstep",
    seed: int | None = None,
    variants: Sequence[Variant] = SUITE_VARIANTS,
    junit_path: Path | None = None,
    console: Console | None = None,
) -> SuiteResult:
    """The main job: run the matrix one run at a time with a progress bar, then finish it."""
    console = console or report.summary_console()
    by_name = {s.name: s for s in scenarios}
    specs = plan_suite(list(by_name), out_dir, mode=mode, seed=seed, variants=variants)
    outcomes: list[RunOutcome] = []
    columns = (
        TextColumn("{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TimeElapsedColumn(),
    )
    with Progress(*columns, console=console, transient=False) as progress:
        task = progress.add_task("suite", total=len(specs))
        for spec in specs:
            progress.update(task, description=f"{spec.scenario} / {spec.variant.name}")
            outcome = execute_run(spec, by_name[spec.scenario], run_fn)
            outcomes.append(outcome)
            if not outcome.ok:
                progress.console.print(
                    f"[red]{spec.scenario} / {spec.variant.name} failed:[/red] {outcome.error}"
                )
            progress.advance(task)
        progress.update(task, description="suite done")
    return finish_suite(outcomes, out_dir, junit_path=junit_path, console=console)
