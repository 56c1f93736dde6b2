"""How the warner reads a deployment's SPaT timing: which likely times it trusts, and the
arrival lag it measures and takes off the timing.

A deployment's SPaTs arrive some time after their own time stamp (moy + DSecond): the air
(3GPP TS 22.185 budgets 0.1 s for a V2X message), and before it the RSU's own
path from the controller (a C-V2X capture the project imported arrives 0.59-0.70 s after its
stamps). Either the SPaT is that old (its phase may have changed since it was made) or the
RSU's clock is behind (its end times read early): both are covered by taking a go phase's
ends earlier and a red's later by the lag: the SPaT in use's own lag (its arrival minus its
stamp), which is what its timing is late by. `ArrivalLag` measures the lag online, per
intersection, as the median of its recent new SPaTs' lags (a steady deployment's lag, not one
late SPaT's; a repeated stamp is no new measurement): a SPaT whose stamp is older
than that usual lag allows (`rlrws.app.consistency.stale_stamp`) is a frozen or stale one.

A lag up to `StalenessSettings.spat_clock_tolerance_s` is the link's nominal latency and the
timing is taken as sent (the rig's link is 0.15 s: its runs are untouched); beyond it, up to
`SpatTimingSettings.lag_bound_s`, the timing is made conservative by the lag beyond the
tolerance (`made_conservative`, said in `SignalTiming.caveat`); beyond the bound the warning
is degraded (`rlrws.app.consistency.clock_disagreement`).
"""

from __future__ import annotations

import dataclasses
import statistics
from collections import OrderedDict, deque
from dataclasses import dataclass
from datetime import datetime

from pydantic import ConfigDict, Field

from rlrws.common.settings_file import StrictNumbers
from rlrws.common.types import Phase, PhaseEvent, SignalTiming
from rlrws.j2735 import IntersectionRef

LATER_BY_LAG = frozenset({Phase.RED})
"""Phases whose ends move later by the lag (the rest of a known phase moves earlier)."""


class SpatTimingSettings(StrictNumbers):
    """How the warner reads SPaT timing (docs/protocol.md, "Timing as the warner reads it")."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    likely_min_confidence: int = Field(
        13,
        ge=0,
        le=15,
        description="a likelyTime sent with a TimeIntervalConfidence below this is not used "
        "(the phase ends on its safe side: a go phase at its minEndTime, a red at its "
        "maxEndTime); J2735's table: 13 is 96 %, a likely time wrong at most 1 change in 25. "
        "A judgement, not tuned; a likelyTime without a confidence is used",
    )
    lag_bound_s: float = Field(
        1.0,
        gt=0,
        description="a SPaT arriving more than this after its own time stamp makes the "
        "warning degraded; up to it the timing is made conservative by the lag beyond "
        "staleness.spat_clock_tolerance_s. Argued from field data: a C-V2X capture arrives "
        "0.59-0.70 s after its stamps (0.3 s of margin above it), the air's budget is 0.1 s "
        "(3GPP TS 22.185's V2X latency): much more is a stale or frozen SPaT",
    )
    lag_window: int = Field(
        20,
        ge=1,
        description="SPaTs per intersection the running lag (their median offset) is taken "
        "over: 2 s at the usual 10 Hz, long enough that one late SPaT does not move it",
    )


@dataclass
class _Lags:
    last_stamp: datetime
    lags_s: deque[float]


class ArrivalLag:
    """Each intersection's recent arrival lags (seconds from a SPaT's stamp to its arrival),
    for at most `max_intersections` intersections (the longest unheard is forgotten first)."""

    def __init__(self, settings: SpatTimingSettings, max_intersections: int) -> None:
        self._window = settings.lag_window
        self._max_intersections = max_intersections
        self._by_ref: OrderedDict[IntersectionRef, _Lags] = OrderedDict()

    def heard(self, ref: IntersectionRef, stamp: datetime | None, arrived: datetime) -> None:
        """A SPaT of `ref` stamped `stamp` (None: it carries none) arrived at `arrived`
        (UTC); a stamp equal to the last one measured (a SPaT repeated) measures nothing."""
        if stamp is None:
            return
        held = self._by_ref.pop(ref, None)
        if held is None:
            held = _Lags(stamp, deque(maxlen=self._window))
        elif stamp == held.last_stamp:
            self._by_ref[ref] = held  # a repeat (frozen, duplicated): nothing new measured
            return
        held.last_stamp = stamp
        held.lags_s.append((arrived - stamp).total_seconds())
        self._by_ref[ref] = held
        while len(self._by_ref) > self._max_intersections:
            self._by_ref.popitem(last=False)

    def lag_s(self, ref: IntersectionRef | None) -> float | None:
        """The intersection's running lag: the median of its last `lag_window` new SPaTs'
        lags (None: none heard with a stamp)."""
        held = self._by_ref.get(ref) if ref is not None else None
        return statistics.median(held.lags_s) if held is not None else None


def made_conservative(
    timing: SignalTiming, lag_s: float | None, allowance_s: float
) -> SignalTiming:
    """`timing` with every go phase's ends earlier and every red's later by the lag beyond
    `allowance_s` (the link's nominal latency), the caveat saying so; as it is when the lag
    is within the allowance or unknown."""
    if lag_s is None or lag_s <= allowance_s:
        return timing
    excess_s = lag_s - allowance_s
    caveat = (
        f"spat {lag_s:.2f} s late on arrival: go phases taken to end {excess_s:.2f} s earlier, "
        f"reds {excess_s:.2f} s later"
    )
    return dataclasses.replace(
        timing,
        events=tuple(_shifted(e, excess_s) for e in timing.events),
        caveat=caveat if timing.caveat is None else f"{timing.caveat}; {caveat}",
    )


def _shifted(event: PhaseEvent, excess_s: float) -> PhaseEvent:
    if event.phase is Phase.UNKNOWN:
        return event
    by_s = excess_s if event.phase in LATER_BY_LAG else -excess_s

    def moved(t: float | None) -> float | None:
        return None if t is None else t + by_s

    return dataclasses.replace(
        event,
        min_end_s=moved(event.min_end_s),
        max_end_s=moved(event.max_end_s),
        likely_end_s=moved(event.likely_end_s),
    )
