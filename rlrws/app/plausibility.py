"""Inputs that decode but cannot be true: rejected before they reach any state.

A decoded value is not a plausible one: a fix 20 m from the last one 0.1 s ago, a MAP of the
same revision with other lanes (a flipped bit that still decodes), a speed no car drives.
Each check returns why it rejects (None: plausible), so the shell counts and logs the reason
and keeps what it had. None of them can lock the warner out: a fix is only compared with a
recent one, and a MAP is compared only with a repeated one of its own intersection.
"""

from __future__ import annotations

import math

from pydantic import ConfigDict, Field

from rlrws.common.settings_file import StrictNumbers
from rlrws.j2735 import MapData
from rlrws.j2735.geometry import LocalFrame

REVISION_MODULO = 128
"""MsgCount and an intersection's revision count 0..127 and wrap."""


class PlausibilitySettings(StrictNumbers):
    """Bounds of what a vehicle can do between two of its fixes."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    max_speed_mps: float = Field(70.0, gt=0, description="no road vehicle here is faster")
    gnss_tolerance_m: float = Field(
        5.0, gt=0, description="a fix may move this much beyond what the speed allows (noise)"
    )
    gnss_compare_s: float = Field(
        1.0,
        gt=0,
        description="a fix is checked against the last accepted one only if that is this "
        "recent; an older one (a gap, a real jump) is a fresh start",
    )
    gnss_frozen_m: float = Field(
        0.5,
        gt=0,
        description="a fix repeating the same position after its speed says it moved this "
        "far is a frozen receiver (noise alone never repeats a position)",
    )
    clock_tolerance_s: float = Field(
        1.0,
        gt=0,
        description="a BSM's DSecond may differ this much from this clock's second (link "
        "latency included); beyond, the sender's clock is off and the fix's age unknown",
    )
    can_gnss_speed_tolerance_mps: float = Field(
        3.0,
        gt=0,
        description="CAN WheelSpeed and the GNSS fix's speed may differ this much (the fix's "
        "latency while braking hard); beyond, one of them is wrong",
    )


def implausible_speed(settings: PlausibilitySettings, speed_mps: float | None) -> str | None:
    """Why a reported speed cannot be a vehicle's (None: unknown, or plausible)."""
    if speed_mps is not None and not 0.0 <= speed_mps <= settings.max_speed_mps:
        return f"speed {speed_mps:.2f} m/s outside 0..{settings.max_speed_mps:g}"
    return None


def gnss_jump(
    settings: PlausibilitySettings,
    last: tuple[float, float, float, float | None] | None,
    fix: tuple[float, float, float, float | None],
) -> str | None:
    """Why the fix `(arrived_s, lat, lon, speed)` cannot follow `last` (or be any vehicle's
    at all), or None.

    The distance allowed is the faster of the two speeds (unknown: the maximum) over the
    time between them, plus `gnss_tolerance_m`."""
    t_s, lat, lon, speed = fix
    if (why := implausible_speed(settings, speed)) is not None or last is None:
        return why
    last_t_s, last_lat, last_lon, last_speed = last
    dt_s = t_s - last_t_s
    if not 0.0 <= dt_s <= settings.gnss_compare_s:
        return None
    speeds = [v for v in (speed, last_speed) if v is not None]
    v_mps = max(speeds) if len(speeds) == 2 else settings.max_speed_mps
    x, y = LocalFrame(last_lat, last_lon).to_xy(lat, lon)
    moved_m, allowed_m = math.hypot(x, y), v_mps * dt_s + settings.gnss_tolerance_m
    if moved_m > allowed_m:
        return f"jump of {moved_m:.1f} m in {dt_s:.2f} s (at most {allowed_m:.1f} m)"
    return None


def gnss_frozen(
    settings: PlausibilitySettings, unchanged_s: float, speed_mps: float | None
) -> str | None:
    """Why a fix whose position has not changed for `unchanged_s` (since the first fix with
    exactly this position) cannot be a live one, or None: at `speed_mps` it should have
    moved more than `gnss_frozen_m`. A vehicle standing still (or one whose speed is unknown)
    cannot tell a frozen receiver from a still one, and needs not."""
    if speed_mps is None or speed_mps * unchanged_s <= settings.gnss_frozen_m:
        return None
    return f"frozen: the same position for {unchanged_s:.2f} s at {speed_mps:.2f} m/s"


DSECOND_CYCLE_MS = 60_000
"""DSecond counts milliseconds within the minute; 60000..65535 are leap seconds and "unknown"."""


def clock_offset(settings: PlausibilitySettings, dsecond_ms: int, own_ms: int) -> str | None:
    """Why a message stamped `dsecond_ms` that arrived at this clock's `own_ms` (DSecond of
    its UTC) comes from a sender whose clock is off, or None (also for an unknown DSecond).
    The difference is taken on the minute's cycle, so it must stay under 30 s to be seen."""
    if not 0 <= dsecond_ms < DSECOND_CYCLE_MS:
        return None
    half = DSECOND_CYCLE_MS // 2
    ahead_ms = (dsecond_ms - own_ms + half) % DSECOND_CYCLE_MS - half
    if abs(ahead_ms) / 1000.0 <= settings.clock_tolerance_s:
        return None
    return f"clock offset: stamped {ahead_ms / 1000.0:+.2f} s from this clock"


def speed_disagreement(
    settings: PlausibilitySettings, can_mps: float, gnss_mps: float | None
) -> str | None:
    """Why CAN's wheel speed and the GNSS speed cannot both be right, or None."""
    if gnss_mps is None or abs(can_mps - gnss_mps) <= settings.can_gnss_speed_tolerance_mps:
        return None
    return f"CAN speed {can_mps:.2f} m/s, GNSS speed {gnss_mps:.2f} m/s"


def _newer(new: int, old: int) -> bool:
    """A revision counts forward from `old` by less than half the cycle."""
    return 0 < (new - old) % REVISION_MODULO < REVISION_MODULO // 2


def map_change(current: MapData | None, new: MapData) -> str | None:
    """Why `new` may not replace `current`, or None if it may; both describe the same
    intersections (the warner holds MAPs per intersection, `rlrws.app.intersections`, and
    asks per intersection).

    An intersection may change only with a newer revision (of the message or of the
    intersection): the same revision with other content is corruption, an older one a
    replay."""
    if current is None or new == current:
        return None
    if _newer(new.msg_issue_revision, current.msg_issue_revision):
        return None
    revisions = zip(new.intersections, current.intersections, strict=True)
    if any(_newer(n.revision, c.revision) for n, c in revisions):
        return None
    return (
        f"other content with no newer revision (msgIssueRevision {new.msg_issue_revision}, "
        f"was {current.msg_issue_revision})"
    )
