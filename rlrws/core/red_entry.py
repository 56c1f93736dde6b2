"""When a trajectory reaches the stop bar, and whether the light is certainly red then.

The gate's rule "never advise going into a red" (`rlrws.core.gate`) judges a decision by
where its own trajectory takes the ego: the warner's plan, or for a warner without one the
ego at its advised acceleration from now. The light is judged on the side that makes the rule
certain, not on the planning side: a permissive phase (green or yellow) may last until its
latest end (`maxEndTime`, else `minEndTime`, else `likelyTime`) and may start as early as the
earliest end of the phase before it; a crossing outside every such window is a crossing on
red, whatever else the SPaT might turn out to mean. So a crossing during the yellow that
follows a green is not one (entering on yellow is legal, and the paper's case logic asks for
a stop only when the ego would be before the bar at the red onset); a crossing after the last
permissive phase's latest end, before the following red can have ended, is.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from rlrws.common.types import X_TL_M, Phase, PhaseEvent, SignalTiming

GO_PHASES = (Phase.GREEN, Phase.YELLOW)


def _finite(*times: float | None) -> list[float]:
    return [t for t in times if t is not None and math.isfinite(t)]


def latest_end_s(event: PhaseEvent) -> float | None:
    """The latest the phase can end: maxEndTime, else minEndTime, else likelyTime."""
    ends = _finite(event.max_end_s, event.min_end_s, event.likely_end_s)
    return ends[0] if ends else None


def earliest_end_s(event: PhaseEvent) -> float | None:
    """The earliest the phase can end: minEndTime, else likelyTime, else maxEndTime."""
    ends = _finite(event.min_end_s, event.likely_end_s, event.max_end_s)
    return ends[0] if ends else None


def go_windows(timing: SignalTiming, now_s: float) -> list[tuple[float, float]]:
    """The intervals from now on in which the light may be permissive (green or yellow).

    Each permissive event from the current one (the first not known to be over, as the gate
    finds it) spans from the earliest end of the event before it (-inf for the current one)
    to its own latest end (inf when it has none). Past the last event the cycle goes on: a
    red of known end is followed by a green from its earliest end on; a green or yellow is
    followed by a red, and nothing is known after an event of unknown end or an UNKNOWN one.
    """
    windows: list[tuple[float, float]] = []
    start_s = -math.inf
    events = _from_current(timing.events, now_s)
    for event in events:
        if event.phase in GO_PHASES:
            latest = latest_end_s(event)
            windows.append((start_s, math.inf if latest is None else latest))
        earliest = earliest_end_s(event)
        if earliest is None:
            return windows
        start_s = earliest
    if events and events[-1].phase is Phase.RED:
        windows.append((start_s, math.inf))
    return windows


def _from_current(events: Sequence[PhaseEvent], now_s: float) -> Sequence[PhaseEvent]:
    for k, event in enumerate(events):
        end_s = event.end_s()
        if end_s is None or now_s < end_s:
            return events[k:]
    return ()


def red_entry(timing: SignalTiming, now_s: float, crossing_s: float) -> float | None:
    """The latest end of the permissive phase before a crossing at `crossing_s` that falls
    outside every window of `go_windows` (a crossing on red); None when the light may be
    permissive then (-inf: red now, with no permissive phase before the crossing)."""
    windows = go_windows(timing, now_s)
    if any(start <= crossing_s <= end for start, end in windows):
        return None
    return max((end for _, end in windows if end < crossing_s), default=-math.inf)


def plan_crossing_s(t_s: Sequence[float], x_m: Sequence[float]) -> float | None:
    """When a planned trajectory reaches the bar, interpolated between its samples; None when
    it does not within its horizon (what lies past the horizon is not planned yet: the next
    decision plans it)."""
    for k in range(1, len(x_m)):
        if x_m[k] >= X_TL_M:
            share = (X_TL_M - x_m[k - 1]) / (x_m[k] - x_m[k - 1])
            return t_s[k - 1] + share * (t_s[k] - t_s[k - 1])
    return None


def accel_crossing_s(now_s: float, x_m: float, v_mps: float, accel_mps2: float) -> float | None:
    """When an ego at x_m (before the bar) moving at v_mps with a constant acceleration
    reaches the bar; None when it comes to rest before it."""
    d_m = X_TL_M - x_m
    if accel_mps2 == 0.0:
        return now_s + d_m / v_mps if v_mps > 0.0 else None
    disc = v_mps * v_mps + 2.0 * accel_mps2 * d_m
    if disc < 0.0:
        return None  # braking, it stops first
    return now_s + (math.sqrt(disc) - v_mps) / accel_mps2
