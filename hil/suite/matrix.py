"""The HIL suite's matrix: every scenario with the proposed warner and its comparisons.

The suite is split so each part can run where it fits: `plan_suite` makes plain, picklable
`RunSpec`s; `execute_run` runs one through an injected `run_fn` (the rig's `run_scenario`,
or a worker's copy of it on a dask cluster later) and never raises; `run_matrix` runs them
sequentially with a progress bar. The paper's targets judge the outcomes (`hil.suite.targets`);
hil.writeup.suite_report writes them up.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any, Protocol

from rich.console import Console

from hil.judge.metrics import Mode
from hil.scenarios.warners import NO_WARNER, check_warner
from hil.sim.drivers import SumoDefault
from hil.suite.progress import step_progress

SUMMARY_WIDTH = 140
SUMO_DEFAULT_DRIVER = SumoDefault.name
"""The paper's comparison: Krauss obeying the light, no warner (`hil.sim.drivers.SumoDefault`)."""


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
"""`run_fn(scenario, *, warner, driver, mode, seed, out_dir, shadows, warner_settings) ->
RunResult` (hil.run.rig)."""


@dataclass(frozen=True, slots=True)
class Variant:
    """One column of the matrix: which warner and driver, and how it appears in the figure.

    `driver` None keeps the scenario's own driver. `gating` variants must pass their
    acceptance checks for the suite to pass; comparison variants only have to complete.
    `shadows`: registered warners run beside it as shadows (`hil.run.participants.shadow`), so
    the report shows their warnings along this variant's trajectory too.
    """

    name: str
    warner: str
    driver: str | None
    color: str
    kinematics: bool
    warning: bool
    gating: bool
    shadows: tuple[str, ...] = ()
    warner_settings: Mapping[str, Any] = field(default_factory=dict)
    """Overrides of the warner's settings on top of the scenario's (`warner_settings`)."""


PAPER_FORMULATION: Mapping[str, Any] = {
    "mpc": {
        "ref_decel_mps2": 1.0,
        "weights": {"jerk": 0.005},
        "lead_speed_cap": False,
        "stop_warning_floor": False,
        "replan_late_pass": False,
    }
}
"""The proposed warner without this project's tuning of what the paper leaves open. The paper
gives no values for the reference braking or the weights ("selected through an empirical
tuning process"): this is the formulation as first built here (v_ref braking 1.0 m/s^2, jerk
weight w2 = 0.005) and without the lead-speed cap, the warning floor (no green while the
ego has to stop) and the re-plan of a pass that does not clear the bar before the red as a
stop, which the paper does not have. The project's tuning (`rlrws.mpc.settings`): 0.6 m/s^2,
0.5, the cap, the floor and the re-plan on. The gate's rule against a green into a red
(`rlrws.core.gate`) holds for every formulation: it is a safety rule, not a tuning."""

PROPOSED = Variant(
    "proposed", "rlrws", None, "tab:blue", True, True, gating=True, shadows=("baseline",)
)
PROPOSED_PAPER = Variant(
    "proposed-paper",
    "rlrws",
    None,
    "tab:cyan",
    True,
    True,
    gating=False,
    warner_settings=PAPER_FORMULATION,
)
BASELINE = Variant("baseline", "baseline", None, "tab:orange", False, True, gating=False)
SUMO_DEFAULT = Variant(
    "sumo-default", NO_WARNER, SUMO_DEFAULT_DRIVER, "tab:purple", True, False, gating=False
)
RED_RUNNER = Variant("red-runner", "rlrws", "red-runner", "tab:brown", False, False, gating=False)
SUITE_VARIANTS = (PROPOSED, PROPOSED_PAPER, BASELINE, SUMO_DEFAULT)
EXTRA_RUNS: tuple[tuple[str, Variant], ...] = (("single-red", RED_RUNNER),)
"""Runs beyond the matrix: a driver who runs the red, so the oracle must see a violation."""


def with_proposed(
    warner: str,
) -> tuple[tuple[Variant, ...], tuple[tuple[str, Variant], ...]]:
    """The matrix and extra runs with `warner` (any registered warner) in the proposed
    warner's place: its columns are judged by the same checks and reproduction targets (the
    paper-formulation column belongs to the proposed warner: it is left out for another)."""
    check_warner(warner, allow_none=False)
    if warner == PROPOSED.warner:
        return SUITE_VARIANTS, EXTRA_RUNS
    proposed = replace(PROPOSED, warner=warner)
    variants = tuple(
        proposed if v is PROPOSED else v for v in SUITE_VARIANTS if v is not PROPOSED_PAPER
    )
    extra = tuple((name, replace(v, warner=warner)) for name, v in EXTRA_RUNS)
    return variants, extra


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
    """What came of one run: its metrics (with acceptance) or the reason it failed, and how
    long it took (`wall_s`: from the call to the run function to its return, its unaided run
    and start-up included, as a campaign's row measures it; not in suite.json, which holds
    what does not change from run to run)."""

    spec: RunSpec
    ok: bool
    error: str | None
    metrics: Mapping[str, Any] | None
    wall_s: float | None = None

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


def plan_suite(
    scenario_names: Sequence[str],
    out_dir: Path,
    *,
    mode: Mode = "lockstep",
    seed: int | None = None,
    variants: Sequence[Variant] = SUITE_VARIANTS,
    extra: Sequence[tuple[str, Variant]] = EXTRA_RUNS,
) -> list[RunSpec]:
    """Every scenario with every variant, then the extra runs of the scenarios present; the
    same seed within a scenario so its runs compare."""
    pairs = [(name, v) for name in scenario_names for v in variants]
    pairs += [(name, v) for name, v in extra if name in scenario_names]
    return [RunSpec(name, v, mode, seed, out_dir / name / v.name) for name, v in pairs]


def execute_run(spec: RunSpec, scenario: NamedScenario, run_fn: RunFn) -> RunOutcome:
    """Run one spec; an exception in the rig becomes a failed outcome with its reason."""
    started = time.monotonic()
    try:
        result = run_fn(
            scenario,
            warner=spec.variant.warner,
            driver=spec.variant.driver,
            mode=spec.mode,
            seed=spec.seed,
            out_dir=spec.out_dir,
            shadows=spec.variant.shadows,
            warner_settings=spec.variant.warner_settings,
        )
    except Exception as exc:  # noqa: BLE001 - any rig failure is this run's failure
        wall_s = round(time.monotonic() - started, 3)
        return RunOutcome(spec, False, f"{type(exc).__name__}: {exc}", None, wall_s)
    wall_s = round(time.monotonic() - started, 3)
    metrics = dict(result.metrics) if result.metrics else None
    return RunOutcome(spec, bool(result.ok), result.error, metrics, wall_s)


def wide_console() -> Console:
    """The terminal's console, or SUMMARY_WIDTH columns wide in a log or pipe (rich would
    assume 80 and fold the summary tables unreadably)."""
    console = Console()
    return console if console.is_terminal else Console(width=SUMMARY_WIDTH)


def run_matrix(
    scenarios: Sequence[NamedScenario],
    run_fn: RunFn,
    out_dir: Path,
    *,
    mode: Mode = "lockstep",
    seed: int | None = None,
    variants: Sequence[Variant] = SUITE_VARIANTS,
    extra: Sequence[tuple[str, Variant]] = EXTRA_RUNS,
    console: Console | None = None,
) -> list[RunOutcome]:
    """Run the suite's matrix one run at a time with a progress bar (hil.suite.targets judges
    it, hil.writeup.suite_report writes it up)."""
    console = console or wide_console()
    by_name = {s.name: s for s in scenarios}
    specs = plan_suite(list(by_name), out_dir, mode=mode, seed=seed, variants=variants, extra=extra)
    outcomes: list[RunOutcome] = []
    with step_progress(console, "runs") as progress:
        for done, spec in enumerate(specs):
            progress(done, len(specs), f"{spec.scenario} / {spec.variant.name}")
            outcome = execute_run(spec, by_name[spec.scenario], run_fn)
            outcomes.append(outcome)
            if not outcome.ok:
                console.print(
                    f"[red]{spec.scenario} / {spec.variant.name} failed:[/red] {outcome.error}"
                )
        progress(len(specs), len(specs), "")
    return outcomes
