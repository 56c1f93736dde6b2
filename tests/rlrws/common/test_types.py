"""The signal timing's phase lookups: `phases_at` answers as `phase_at` does, time by time."""

from __future__ import annotations

import math

from rlrws.common.types import Phase, PhaseEvent, SignalTiming

TIMING = SignalTiming(
    stamp_s=0.0,
    events=(
        PhaseEvent(Phase.GREEN, min_end_s=4.0, max_end_s=9.0),
        PhaseEvent(Phase.YELLOW, likely_end_s=7.0, min_end_s=math.nan),
        PhaseEvent(Phase.RED, min_end_s=20.0),  # no maxEndTime: a red that lasts
        PhaseEvent(Phase.GREEN, max_end_s=40.0),
    ),
)
TIMES_S = (-1.0, 0.0, 3.9, 4.0, 6.9, 7.0, 19.9, 20.0, 100.0, math.inf)


def test_phases_at_is_phase_at_of_each_time() -> None:
    assert TIMING.phases_at(TIMES_S) == [TIMING.phase_at(t) for t in TIMES_S]
    assert TIMING.phases_at(TIMES_S) == [Phase.GREEN] * 3 + [Phase.YELLOW] * 2 + [Phase.RED] * 5


def test_past_the_last_known_end_the_phase_is_unknown() -> None:
    ended = SignalTiming(stamp_s=0.0, events=(PhaseEvent(Phase.GREEN, max_end_s=5.0),))
    assert ended.phases_at((4.0, 5.0)) == [Phase.GREEN, Phase.UNKNOWN]
    assert SignalTiming(stamp_s=0.0, events=()).phases_at((0.0,)) == [Phase.UNKNOWN]
