"""The closed loop, once: SUMO, the simulated driver and the oracle around a warning source.

Every SUMO step (0.1 s) `run_loop` steps the world, hands the step's truth to the warning
source (the rig's bus: truth published, time advanced; MIL: the core called in-process behind
the same latency model), reads the warning shown to the driver, lets the oracle judge the step
and the trajectory record it, and lets the driver act on the ego. The rig and MIL differ only
in their `WarningSource`, so a scenario, a driver or an oracle rule behaves the same in both.
"""

from __future__ import annotations

from typing import Protocol

from hil.drivers import Driver, DriverWarning
from hil.oracle import Oracle
from hil.sumo_sim import STEP_S, SumoWorld, Truth
from hil.trajectory import TrajectoryRow, TrajectoryWriter, row_from_step


class WarningSource(Protocol):
    """Where the driver's warnings come from. `step` sees every step's truth (k: the step's
    index from 0) before `shown` is asked; `finish` runs once after the last step."""

    def step(self, k: int, truth: Truth) -> None: ...

    def shown(self) -> DriverWarning | None: ...

    def finish(self) -> None: ...


class NoWarnings:
    """No warner at all (the SUMO default comparison): the display stays dark."""

    def step(self, k: int, truth: Truth) -> None:
        """Nothing listens to the truth."""

    def shown(self) -> None:
        return None

    def finish(self) -> None:
        """Nothing to finish."""


def run_loop(
    world: SumoWorld,
    duration_s: float,
    source: WarningSource,
    driver: Driver,
    oracle: Oracle,
    writer: TrajectoryWriter | None = None,
) -> list[TrajectoryRow]:
    """Drive `world` for `duration_s` (or until the ego has left the network); the rows of the
    steps the oracle judged on the ego's approach, also written to `writer` as they come."""
    rows: list[TrajectoryRow] = []
    for k in range(round(duration_s / STEP_S)):
        truth = world.step()
        source.step(k, truth)
        shown = source.shown()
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
        world.apply_ego_accel(driver.accel(truth.t_s, truth.ego, shown))
    source.finish()
    return rows
