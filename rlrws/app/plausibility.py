"""Inputs that decode but cannot be true: rejected before they reach any state.

A decoded value is not a plausible one: a fix 20 m from the last one 0.1 s ago, a MAP of the
same revision with other lanes (a flipped bit that still decodes), a speed no car drives.
Each check returns why it rejects (None: plausible), so the shell counts and logs the reason
and keeps what it had. None of them can lock the warner out: a fix is only compared with a
recent one, and a MAP is compared only with a repeated one of its own intersection.
"""

from __future__ import annotations

import math

from pydantic import BaseModel, ConfigDict, Field

from rlrws.j2735 import MapData
from rlrws.j2735.geometry import LocalFrame

REVISION_MODULO = 128
"""MsgCount and an intersection's revision count 0..127 and wrap."""


class PlausibilitySettings(BaseModel):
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
