"""Surrogate safety measures of a run, from its truth trajectory, as traffic-safety analysis
computes them (docs/oracle.md, "Surrogate safety measures").

A run that ends without a violation or a collision may still have come close to one; these
measures say how close, on the scales safety engineers already use for simulated traffic
(FHWA's Surrogate Safety Assessment Model, Gettman & Head 2003):

- time to collision with the lead (TTC, its minimum over the run),
- the deceleration rate to avoid the crash (DRAC, its maximum),
- the time exposed to a TTC below 1.5 s (TET, Minderhoud & Bovy 2001; SSAM's default
  threshold),
- whether the ego was in the type I dilemma zone when its light turned yellow (Gazis,
  Herman & Maradudin 1960; ITE's change interval, with the need oracle's t_r and b_c).

Pure functions of the trajectory's rows (`hil.sim.trajectory.TrajectoryRow`). A measure that
is undefined for the run (no lead, never closing on it, no yellow onset seen) is None, never
0 or infinity, so an acceptance check on it fails rather than passes by accident.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

from pydantic import ConfigDict, Field

from hil.judge.need import NeedSettings, comfortable_stop_m
from hil.sim.trajectory import TrajectoryRow
from rlrws.common.settings_file import StrictNumbers

TTC_EXPOSURE_THRESHOLD_S = 1.5
"""SSAM's default TTC threshold of a conflict (Gettman et al. 2008): TET counts the time
below it."""


class SurrogateSettings(StrictNumbers):
    """The thresholds of the measures; `need` is the need oracle's, so the dilemma zone and the
    ground truth of need share t_r and b_c."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    ttc_threshold_s: float = Field(
        TTC_EXPOSURE_THRESHOLD_S, gt=0, description="TET counts the time with TTC below this"
    )
    closing_speed_mps: float = Field(
        0.01, gt=0, description="TTC and DRAC are taken only above this closing speed"
    )
    clearing_length_m: float = Field(
        0.0,
        ge=0,
        description="what the ego must cover past the bar within the yellow to clear (W + L); "
        "0: entering on yellow is legal, as the oracle judges a violation",
    )
    need: NeedSettings = NeedSettings()


@dataclass(frozen=True, slots=True)
class YellowOnset:
    """The ego at the instant its light turned yellow, and how long that yellow lasted."""

    t_s: float
    x_m: float
    v_mps: float
    yellow_s: float


def closing_speed_mps(row: TrajectoryRow) -> float | None:
    """Ego speed minus lead speed (positive: closing in), None without a lead."""
    if row.lead_v_mps is None or row.lead_x_m is None:
        return None
    return row.v_mps - row.lead_v_mps


def ttc_s(row: TrajectoryRow, settings: SurrogateSettings) -> float | None:
    """Time to collision with the lead at constant speeds, gap / closing speed; 0 at a gap of
    0 or less (the crash is there); None without a lead or when not closing in."""
    gap, closing = row.gap_m(), closing_speed_mps(row)
    if gap is None or closing is None or closing <= settings.closing_speed_mps:
        return None
    return max(gap, 0.0) / closing


def drac_mps2(row: TrajectoryRow, settings: SurrogateSettings) -> float | None:
    """Deceleration rate to avoid the crash, closing speed^2 / (2 gap): the constant
    deceleration (relative to the lead) that just avoids it. None without a lead, when not
    closing in, or at a gap of 0 or less (the crash has happened: `collision`)."""
    gap, closing = row.gap_m(), closing_speed_mps(row)
    if gap is None or closing is None or closing <= settings.closing_speed_mps or gap <= 0.0:
        return None
    return closing * closing / (2.0 * gap)


def step_durations_s(rows: Sequence[TrajectoryRow]) -> list[float]:
    """Each row's step length: to the next row; the last lasts as long as the one before
    (the convention of the warning-quality times, `hil.judge.metrics.need_steps`)."""
    dts = [b.t_s - a.t_s for a, b in zip(rows, rows[1:], strict=False)]
    dts.append(dts[-1] if dts else 0.0)
    return dts


def ttc_exposure_s(rows: Sequence[TrajectoryRow], settings: SurrogateSettings) -> float | None:
    """Time exposed to TTC below the threshold (TET): the steps whose TTC is below it, each
    with its duration. None when TTC is defined at no step (no lead, never closing)."""
    ttcs = [ttc_s(r, settings) for r in rows]
    if all(t is None for t in ttcs):
        return None
    exposed = zip(ttcs, step_durations_s(rows), strict=True)
    return sum((dt for t, dt in exposed if t is not None and t < settings.ttc_threshold_s), 0.0)


def yellow_onsets(rows: Sequence[TrajectoryRow]) -> list[YellowOnset]:
    """Every green-to-yellow change between two consecutive rows whose yellow is followed by
    a red in the rows. A row's signal governed the step that ended at it, so the yellow began
    at the previous row (the ego's state then) and lasted until the row before the first red.
    A yellow the rows start in, end in, or that turns green again is not an onset."""
    onsets = []
    for k in range(1, len(rows)):
        if rows[k - 1].signal != "G" or rows[k].signal != "Y":
            continue
        j = k
        while j < len(rows) and rows[j].signal == "Y":
            j += 1
        if j == len(rows) or rows[j].signal != "R":
            continue
        before = rows[k - 1]
        yellow_s = rows[j - 1].t_s - before.t_s
        onsets.append(YellowOnset(before.t_s, before.x_m, before.v_mps, yellow_s))
    return onsets


def dilemma_zone_m(
    v_mps: float, yellow_s: float, settings: SurrogateSettings
) -> tuple[float, float] | None:
    """The type I dilemma zone at speed `v_mps` for a yellow of `yellow_s`, as distances to the
    bar (near, far): nearer than `far` a comfortable stop (t_r at the speed, then b_c) no longer
    ends before the bar; farther than `near` the ego at its speed does not clear within the
    yellow. None when the zone is empty: the yellow is at least ITE's t_r + v / (2 b_c) (less
    the clearing length)."""
    near_m = v_mps * yellow_s - settings.clearing_length_m
    far_m = comfortable_stop_m(v_mps, settings.need)
    return (near_m, far_m) if near_m < far_m else None


def in_dilemma_zone(onset: YellowOnset, settings: SurrogateSettings) -> bool:
    """Whether the ego at the yellow onset could neither stop comfortably before the bar nor
    clear it within the yellow at its speed. Past the bar it is in no zone."""
    if onset.x_m >= 0.0:
        return False
    zone = dilemma_zone_m(onset.v_mps, onset.yellow_s, settings)
    return zone is not None and zone[0] < -onset.x_m < zone[1]


def dilemma_at_yellow(rows: Sequence[TrajectoryRow], settings: SurrogateSettings) -> bool | None:
    """Whether the ego was in the dilemma zone at any yellow onset of the rows; None when the
    rows hold no yellow onset (`yellow_onsets`)."""
    onsets = yellow_onsets(rows)
    if not onsets:
        return None
    return any(in_dilemma_zone(o, settings) for o in onsets)


def _extreme(values: Sequence[float | None], pick: Callable[[list[float]], float]) -> float | None:
    present = [v for v in values if v is not None]
    return pick(present) if present else None


def surrogate_measures(
    rows: Sequence[TrajectoryRow], settings: SurrogateSettings | None = None
) -> dict[str, float | bool | None]:
    """The run's surrogate safety measures, unrounded (`hil.judge.metrics` rounds them into
    `metrics.json` `surrogate_safety`): ttc_min_s, drac_max_mps2, ttc_exposure_s,
    dilemma_at_yellow."""
    settings = settings or SurrogateSettings()
    return {
        "ttc_min_s": _extreme([ttc_s(r, settings) for r in rows], min),
        "drac_max_mps2": _extreme([drac_mps2(r, settings) for r in rows], max),
        "ttc_exposure_s": ttc_exposure_s(rows, settings),
        "dilemma_at_yellow": dilemma_at_yellow(rows, settings),
    }
