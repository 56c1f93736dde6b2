"""Ground truth of need: at an instant, what the ego has to do at its light, from SUMO truth.

The warner is judged against this, not against what it predicted. Positions are the ego's
front bumper relative to its stop bar (negative before it); `red_onset_s` and `red_end_s`
are the times the ego's signal group turns red and green again, from the controller's plan.
`docs/oracle.md` gives the formulas and where each constant comes from.

- GO: the ego can pass legally. Either it reaches the bar before the red (at its speed, or
  speeding up at a comfortable acceleration without passing the speed limit), or, at its
  speed, it reaches the bar only after the red has ended.
- STOP: it cannot pass legally, and a comfortable stop (a perception-reaction time at its
  speed, then the comfortable deceleration) still ends before the bar.
- DILEMMA: neither: it can neither pass legally nor stop comfortably.
- NONE: nothing to judge: the ego is past the bar or off its approach.
"""

from __future__ import annotations

import math
from enum import StrEnum

from pydantic import ConfigDict, Field

from rlrws.common.params import PAPER_MPC, PAPER_TRAFFIC
from rlrws.common.settings_file import StrictNumbers


class Need(StrEnum):
    GO = "go"
    STOP = "stop"
    DILEMMA = "dilemma"
    NONE = "none"

    @property
    def stop_needed(self) -> bool:
        """The ego cannot pass legally (whether or not it can still stop comfortably)."""
        return self in (Need.STOP, Need.DILEMMA)


class NeedSettings(StrictNumbers):
    """The constants of the need oracle; docs/oracle.md says where each comes from."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    reaction_s: float = Field(1.0, ge=0, description="perception-reaction time (ITE)")
    comfortable_decel_mps2: float = Field(
        3.0, gt=0, description="comfortable deceleration (ITE yellow interval, 10 ft/s^2)"
    )
    comfortable_accel_mps2: float = Field(
        PAPER_MPC.a_max_mps2, ge=0, description="acceleration to clear (the paper's a_max)"
    )
    speed_limit_mps: float = Field(
        PAPER_TRAFFIC.v0_mps, gt=0, description="approach speed limit (the paper's v0, 55 mph)"
    )


def clearing_distance_m(v_mps: float, time_s: float, settings: NeedSettings) -> float:
    """How far the ego gets in `time_s`, speeding up comfortably to the limit (never slower
    than its speed: a car already above the limit keeps its speed)."""
    if time_s <= 0.0:
        return 0.0
    if math.isinf(time_s):
        return math.inf
    a = settings.comfortable_accel_mps2
    v_top = max(v_mps, settings.speed_limit_mps)
    if a <= 0.0 or v_mps >= v_top:
        return v_mps * time_s
    t_acc = (v_top - v_mps) / a
    if time_s <= t_acc:
        return v_mps * time_s + 0.5 * a * time_s * time_s
    return v_mps * t_acc + 0.5 * a * t_acc * t_acc + v_top * (time_s - t_acc)


def comfortable_stop_m(v_mps: float, settings: NeedSettings) -> float:
    """Distance a comfortable stop takes: reaction at the speed, then the deceleration."""
    return v_mps * settings.reaction_s + v_mps * v_mps / (2.0 * settings.comfortable_decel_mps2)


def stop_margin_s(x_m: float, v_mps: float, settings: NeedSettings) -> float | None:
    """Time left, at this speed, before a comfortable stop is no longer possible (None when
    the ego is not moving: it can always stay)."""
    if v_mps <= 0.0:
        return None
    return (-x_m - comfortable_stop_m(v_mps, settings)) / v_mps


def need_at(
    t_s: float,
    x_m: float | None,
    v_mps: float,
    red_onset_s: float,
    red_end_s: float,
    settings: NeedSettings,
) -> Need:
    """The need of an ego at `x_m` with speed `v_mps` at `t_s`, for a red from `red_onset_s`
    (<= t_s: red now; inf: no red in the plan) to `red_end_s` (inf: red of unknown end)."""
    if x_m is None or x_m >= 0.0:
        return Need.NONE
    distance_m = -x_m
    if clearing_distance_m(v_mps, red_onset_s - t_s, settings) >= distance_m:
        return Need.GO
    if v_mps > 0.0 and math.isfinite(red_end_s) and t_s + distance_m / v_mps >= red_end_s:
        return Need.GO  # it arrives on the next green at its speed
    if comfortable_stop_m(v_mps, settings) <= distance_m:
        return Need.STOP
    return Need.DILEMMA
