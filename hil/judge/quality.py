"""Warning quality: every warning scored against the ground truth of need (`hil.judge.need`).

The oracle of violations judges what happened at the bar; this judges what the driver was
shown on the way: a stop needed and not warned, a warning where none was needed, advice to
accelerate while a stop was needed, a green while a stop was needed, a green while the ego's
own light was red, a colour that goes back and forth. Scores are computed per step of the run
(0.1 s, the warning the driver saw at that step) and per decision of the warner;
`docs/oracle.md` defines each one.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from pydantic import ConfigDict, Field

from hil.judge.need import Need, NeedSettings, stop_margin_s
from hil.sim.warning import ReceivedWarning
from rlrws.common.display import NO_COLOR
from rlrws.common.params import ColorBands
from rlrws.common.settings_file import StrictNumbers
from rlrws.common.types import Phase, WarningStatus

COLOR_LEVEL = {"green": 0, "yellow": 1, "red": 2}


class QualitySettings(StrictNumbers):
    """Thresholds of the scores."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    warning_from: float = Field(ColorBands().yellow_from, description="u of a warning")
    moving_mps: float = Field(0.1, ge=0, description="slower than this the ego stands")
    false_green_above_mps: float = Field(2.0, ge=0, description="green counts above this")
    go_accel_mps2: float = Field(
        2.6,
        gt=0,
        description="how a driver told green pulls away, for green_at_red_s's 'could reach the "
        "bar before the red ends' (SUMO's default passenger acceleration, not tuned)",
    )
    need: NeedSettings = NeedSettings()


@dataclass(frozen=True, slots=True)
class NeedStep:
    """One step of the ego with its need and the warning it was shown then (None: none
    shown yet; colour `none`: a warning without advice), lasting `dt_s`. `signal` is the
    ego's own signal as SUMO ran it over the step (the truth, not what the warner was told;
    `hil.judge.metrics.need_steps` says which row's); `red_left_s` how long that signal stays
    red from the step's start (0 where it is not red, inf where the red lasts to the end of
    the run: also the default, for steps made by hand)."""

    t_s: float
    x_m: float
    v_mps: float
    need: Need
    shown_value: float | None
    shown_color: str | None
    dt_s: float
    signal: Phase
    red_left_s: float = math.inf


def _advice(step: NeedStep) -> float | None:
    """The value shown at the step, None when nothing with advice was shown."""
    return None if step.shown_color in (None, NO_COLOR) else step.shown_value


def green_at_red(step: NeedStep, go_accel_mps2: float) -> bool:
    """A green shown while the ego, before its stop bar, faces its own red that it could
    reach before the red ends (`NeedStep.red_left_s`): the display contradicts the light.
    Not gated on speed as `false_green_s` is, because the case it exists for is the ego
    standing at the bar on red and told green (a driver who trusts it moves off into the
    red). "Could reach": pulling away at `go_accel_mps2` from its speed now, it covers the
    distance to the bar within the red; a green shown far out to an ego that arrives after
    the red has ended, however it drives, is the right advice (glide on), not this defect.
    Only red counts: a green in the yellow before a red is `false_green_s`'s when a stop is
    needed and a fair "you clear it" otherwise. Past the bar (x >= 0, where the oracle
    counts the crossing) no warning applies."""
    if step.shown_color != "green" or step.signal is not Phase.RED or step.x_m >= 0.0:
        return False
    t_s = step.red_left_s
    return math.isinf(t_s) or step.v_mps * t_s + 0.5 * go_accel_mps2 * t_s**2 >= -step.x_m


def flip_flops(colors: Sequence[str]) -> int:
    """Reversals of the colour's direction: yellow -> green -> yellow is one, as is
    red -> yellow -> red; a colour that only rises, or only falls, never flips."""
    levels = [COLOR_LEVEL[c] for c in colors if c in COLOR_LEVEL]
    directions = [b - a for a, b in zip(levels, levels[1:], strict=False) if b != a]
    return sum(1 for a, b in zip(directions, directions[1:], strict=False) if (a > 0) != (b > 0))


def warning_quality(
    steps: Sequence[NeedStep],
    decisions: Sequence[ReceivedWarning],
    settings: QualitySettings | None = None,
) -> dict[str, float | int | bool | None]:
    """The per-run scores (unrounded; `hil.judge.metrics` rounds them for metrics.json)."""
    s = settings or QualitySettings()
    warned = [st for st in steps if (u := _advice(st)) is not None and u >= s.warning_from]
    stop_steps = [st for st in steps if st.need is Need.STOP]
    warned_in_stop = [st for st in warned if st.need is Need.STOP]
    lead_time_s = None
    if warned_in_stop:
        first = warned_in_stop[0]
        lead_time_s = stop_margin_s(first.x_m, first.v_mps, s.need)
    moving_stop = [st for st in steps if st.need.stop_needed and st.v_mps > s.moving_mps]
    advised_decisions = [d for d in decisions if d.color != NO_COLOR]
    degraded = sum(1 for d in decisions if d.status == WarningStatus.DEGRADED)
    return {
        "stop_needed": bool(stop_steps),
        "missed": bool(stop_steps) and not warned_in_stop,
        "lead_time_s": lead_time_s,
        "nuisance_s": sum((st.dt_s for st in warned if st.need is Need.GO), 0.0),
        "accel_advice_when_stop_needed_s": sum(
            (st.dt_s for st in moving_stop if (u := _advice(st)) is not None and u < 0.0),
            0.0,
        ),
        "false_green_s": sum(
            (
                st.dt_s
                for st in moving_stop
                if st.shown_color == "green" and st.v_mps > s.false_green_above_mps
            ),
            0.0,
        ),
        "green_at_red_s": sum(
            (st.dt_s for st in steps if green_at_red(st, s.go_accel_mps2)),
            0.0,
        ),
        "flip_flops": flip_flops([d.color for d in advised_decisions]),
        "degraded_share": degraded / len(decisions) if decisions else None,
    }


def needs_at(needs: Sequence[tuple[float, Need]], times_s: Sequence[float]) -> list[Need]:
    """The need of the last step at or before each of `times_s` (both in time order; NONE
    before the first step), in one walk over the steps."""
    out: list[Need] = []
    k, need = 0, Need.NONE
    for t_s in times_s:
        while k < len(needs) and needs[k][0] <= t_s + 1e-9:
            need, k = needs[k][1], k + 1
        out.append(need)
    return out
