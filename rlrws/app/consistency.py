"""SPaT that decodes and is plausible on its own but disagrees with the clock or the MAP.

These are the defects deployed SPaT applications meet (jpo-conflictmonitor's event types):
a SPaT whose own timestamp is far from when it arrived (a frozen or stale SPaT, an RSU clock
offset), a SPaT and a MAP of different intersections or of different signal groups
(intersection reference and signal group alignment), a movement without timing (SPaT minimum
data). Each check says why the SPaT cannot be trusted now (None: it can), and the shell
warns `degraded`, uncoloured, for as long as it holds; the first consistent SPaT clears it.
"""

from __future__ import annotations

from datetime import datetime

from rlrws.common.types import SignalTiming
from rlrws.core.gate import current_event
from rlrws.j2735 import MapData, Spat
from rlrws.j2735.timefields import moy_dsecond_to_utc, resolve_year


def stamp_offset_s(spat: Spat, arrived_utc: datetime) -> float | None:
    """How far the SPaT's own time (moy + DSecond) is behind its arrival, in seconds
    (negative: ahead of the receiver's clock), the largest over its intersections; None if
    it carries no time of its own."""
    offsets = []
    for inter in spat.intersections:
        moy = inter.moy if inter.moy is not None else spat.timestamp_moy
        if moy is None:
            continue
        made = moy_dsecond_to_utc(moy, inter.timestamp_ms, resolve_year(moy, arrived_utc))
        if made is not None:
            offsets.append((arrived_utc - made).total_seconds())
    return max(offsets, key=abs) if offsets else None


def clock_disagreement(offset_s: float | None, tolerance_s: float) -> str | None:
    """Why a SPaT stamped `offset_s` before its arrival cannot be current (None: within
    `tolerance_s`, or no stamp to compare)."""
    if offset_s is None or abs(offset_s) <= tolerance_s:
        return None
    if offset_s > 0:
        return f"spat timestamp {offset_s:.1f} s old on arrival (frozen, stale or RSU clock behind)"
    return f"spat timestamp {-offset_s:.1f} s ahead of this clock (RSU clock ahead)"


def map_mismatch(spat: Spat, map_data: MapData) -> str | None:
    """Why the SPaT does not go with the MAP: no intersection in common, or signal groups
    of the MAP's lanes that the SPaT of that intersection does not carry."""
    spat_ids = {i.id for i in spat.intersections}
    map_ids = {i.id for i in map_data.intersections}
    common = spat_ids & map_ids
    if not common:
        return f"spat for intersection {sorted(spat_ids)}, map for {sorted(map_ids)}"
    for inter in spat.intersections:
        if inter.id not in common:
            continue
        geometry = map_data.intersection(inter.id)
        assert geometry is not None
        used = {
            c.signal_group
            for lane in geometry.lanes
            for c in lane.connections
            if c.signal_group is not None
        }
        missing = used - {s.signal_group for s in inter.states}
        if missing:
            return (
                f"spat of intersection {inter.id} lacks signal groups {sorted(missing)} of its map"
            )
    return None


def timing_missing(
    timing: SignalTiming | None, signal_group: int | None, now_s: float
) -> str | None:
    """Why the ego's movement has no usable timing: its current phase carries no end time
    at all (None: it has one, or there is no movement to judge)."""
    if timing is None or not timing.events:
        return None
    current = current_event(timing, now_s)
    if current is not None and current.end_s() is None:
        return f"spat timing missing for signal group {signal_group}"
    return None
