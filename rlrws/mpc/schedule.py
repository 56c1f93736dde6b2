"""Horizon and terminal buffer d_tl as the ego nears the stop bar (Section 3.2.3).

Closer to the bar less time is needed to reach it and the stop must be closer to it, so the
horizon shortens and d_tl tightens: 10 s / 20 m, then 10 s / 15 m from 60 m, 8 s / 10 m from
40 m, 6 s / 5 m from 20 m.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True, slots=True)
class HorizonStage:
    from_distance_m: float
    horizon_s: float
    d_tl_m: float


PAPER_SCHEDULE: tuple[HorizonStage, ...] = (
    HorizonStage(20.0, 6.0, 5.0),
    HorizonStage(40.0, 8.0, 10.0),
    HorizonStage(60.0, 10.0, 15.0),
)
FAR_STAGE = HorizonStage(float("inf"), 10.0, 20.0)


def stages(far_horizon_s: float = 10.0) -> tuple[HorizonStage, ...]:
    """Every stage, nearest first; the far one has the configured horizon."""
    return (
        *PAPER_SCHEDULE,
        HorizonStage(FAR_STAGE.from_distance_m, far_horizon_s, FAR_STAGE.d_tl_m),
    )


def horizon_stage(distance_to_bar_m: float, far_horizon_s: float = 10.0) -> HorizonStage:
    """The stage for an ego `distance_to_bar_m` before the bar (the first one it is within)."""
    return next(s for s in stages(far_horizon_s) if distance_to_bar_m <= s.from_distance_m)


def horizon_steps(horizon_s: float, dt_s: float) -> int:
    """Number of Euler steps in a horizon (50, 40, 30 at dt 0.2 s)."""
    return max(1, round(horizon_s / dt_s))
