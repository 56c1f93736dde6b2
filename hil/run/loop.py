"""The closed loop, once: SUMO, the simulated driver and the oracle around a warning source.

Every SUMO step (0.1 s) `run_loop` steps the world, hands the step's truth to the warning
source (the rig's bus: truth published, time advanced; MIL: the core called in-process behind
the scenario's link, as the rig's), reads the warning shown to the driver, lets the oracle
judge the step and the trajectory record it, and lets the driver act on the ego. The rig and
MIL differ only in their `WarningSource`, so a scenario, a driver or an oracle rule behaves the
same in both.

The driver acts only on a fresh warning (`WarningAges`): the age of the warning shown, from
its creation to the moment the driver acts, on the run's clock, is measured at every step it
acts, and a warning older than `MAX_WARNING_AGE_S` is handed to the driver as none. The
trajectory still shows what the display showed.
"""

from __future__ import annotations

from typing import Protocol

from hil.judge.oracle import Oracle
from hil.sim.drivers import MAX_WARNING_AGE_S, Driver
from hil.sim.sumo import STEP_S, SumoWorld, Truth
from hil.sim.trajectory import TrajectoryRow, TrajectoryWriter, row_from_step
from hil.sim.warning import ReceivedWarning
from hil.suite.progress import StepProgress


class WarningSource(Protocol):
    """Where the driver's warnings come from. `step` sees every step's truth (k: the step's
    index from 0) before `shown` is asked; `clock_s(t_s)` is the run's clock as the driver acts
    on the step at t_s (t_s itself where the loop owns time: lockstep, MIL; the wall clock on
    the run's epoch in realtime); `finish` runs once after the last step."""

    def step(self, k: int, truth: Truth) -> None: ...

    def shown(self) -> ReceivedWarning | None: ...

    def clock_s(self, t_s: float) -> float: ...

    def finish(self) -> None: ...


PROGRESS_EVERY = round(1.0 / STEP_S)
"""Steps between two progress calls: one a simulated second."""


class NoWarnings:
    """No warner at all (the SUMO default comparison): the display stays dark."""

    def step(self, k: int, truth: Truth) -> None:
        """Nothing listens to the truth."""

    def shown(self) -> None:
        return None

    def clock_s(self, t_s: float) -> float:
        return t_s

    def finish(self) -> None:
        """Nothing to finish."""


class WarningAges:
    """The driver's side of a warning's freshness. At every step the driver acts, the age of
    the warning shown (the run's clock then minus the warning's `created_s`; None before the
    first warning) is recorded in `ages_s`, and the warning is passed on only if it is at most
    `max_age_s` old: an older one is no warning to the driver."""

    def __init__(self, max_age_s: float = MAX_WARNING_AGE_S) -> None:
        self.max_age_s = max_age_s
        self.ages_s: list[float | None] = []

    def fresh(self, now_s: float, shown: ReceivedWarning | None) -> ReceivedWarning | None:
        age_s = None if shown is None else now_s - shown.created_s
        self.ages_s.append(age_s)
        return shown if age_s is not None and age_s <= self.max_age_s else None


def run_loop(
    world: SumoWorld,
    duration_s: float,
    source: WarningSource,
    driver: Driver,
    oracle: Oracle,
    writer: TrajectoryWriter | None = None,
    ages: WarningAges | None = None,
    progress: StepProgress | None = None,
) -> list[TrajectoryRow]:
    """Drive `world` for `duration_s` (or until the ego has left the network); the rows of the
    steps the oracle judged on the ego's approach, also written to `writer` as they come.
    `ages` gets the age of the warning at every step the driver acts; `progress` is told how
    far the run has come, once a simulated second (`what`: the status of the warning shown, or
    that none is yet), and at its end."""
    ages = ages if ages is not None else WarningAges()
    rows: list[TrajectoryRow] = []
    for k in range(round(duration_s / STEP_S)):
        truth = world.step()
        source.step(k, truth)
        shown = source.shown()
        if progress is not None and k % PROGRESS_EVERY == 0:
            progress(truth.t_s, duration_s, f"warner: {shown.status}" if shown else "starting")
        quantities = oracle.update(truth)
        if quantities is not None and quantities.x_m is not None:
            row = row_from_step(
                quantities,
                shown.value if shown else None,
                shown.color if shown else None,
            )
            if writer is not None:
                writer.write(row)
            rows.append(row)
        if truth.ego is None:
            if rows:
                break  # the ego has left the network
            continue
        fresh = ages.fresh(source.clock_s(truth.t_s), shown)
        accel = driver.accel(truth.t_s, truth.ego, fresh)
        world.apply_ego_accel(accel, driver.sees_signal(truth.t_s, truth.ego, fresh))
    source.finish()
    if progress is not None:
        progress(duration_s, duration_s, "")
    return rows
