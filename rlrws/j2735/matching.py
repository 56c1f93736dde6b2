"""Map matching: a GNSS fix -> ingress lane, signal group and distance to the stop bar.

Every ingress lane is a polyline from its stop bar (first node) outwards; a vehicle on it
travels towards the bar. A fix matches a lane when its perpendicular offset is within half
the lane width plus a margin and its heading is within a tolerance of the lane's direction of
travel; among matches the smallest offset wins. The first segment is extended `past_bar_m`
past the bar so a vehicle that has just crossed it still matches, with a negative distance:
the true one, also for a fix within reach of the extension's end (a little beyond it).

GNSS heading is noise at standstill (a stopped car reports anything), so the heading is tested
only at `heading_min_speed_mps` or faster. And a vehicle keeps its lane: a fix within the
width of the lane its previous fix matched (`last`) matches that lane again, even where another
lane is nearer, so a queue at the bar does not flicker between lanes.
Segments of all ingress lanes are held in NumPy arrays, so one match is a few vector ops.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from rlrws.j2735.geometry import LocalFrame, frame_of, ingress_lanes_checked
from rlrws.j2735.messages import (
    AllowedManeuvers,
    Connection,
    IntersectionGeometry,
    IntersectionRef,
    MapData,
)


@dataclass(frozen=True, slots=True)
class MatcherSettings:
    """Tolerances of the matcher (validated at construction)."""

    lateral_margin_m: float = 1.0  # beyond half the lane width
    max_heading_error_deg: float = 45.0
    past_bar_m: float = 10.0  # how far beyond the stop bar the lane is extended for matching
    # Below this speed the heading is not tested. GNSS heading is the direction of the
    # measured velocity, noise once the car stops: the real BSMs of ../shared/interop/j2735
    # at 0-0.3 m/s report anything from 0 to 322 deg (SAE J2945/1 wants senders to hold
    # the heading at low speed; not every sender does). 2 m/s (7 km/h) leaves room for a car
    # creeping up in a queue.
    heading_min_speed_mps: float = 2.0

    def __post_init__(self) -> None:
        names = ("lateral_margin_m", "max_heading_error_deg", "past_bar_m")
        for name in (*names, "heading_min_speed_mps"):
            value = getattr(self, name)
            if not (isinstance(value, int | float) and math.isfinite(value) and value >= 0):
                raise ValueError(f"MatcherSettings.{name} must be a finite number >= 0: {value!r}")


@dataclass(frozen=True, slots=True)
class MatchResult:
    """Outcome of one match. When `on_ingress` is False, `reason` says why and the lane
    fields are None. `distance_to_stop_bar_m` is along the lane, positive before the bar;
    `lateral_offset_m` is positive to the right of the direction of travel."""

    on_ingress: bool
    intersection_id: int | None = None
    lane_id: int | None = None
    approach_id: int | None = None
    signal_group: int | None = None
    signal_groups: tuple[int, ...] = ()
    distance_to_stop_bar_m: float | None = None
    lateral_offset_m: float | None = None
    heading_error_deg: float | None = None
    reason: str | None = None
    region: int | None = None

    @property
    def intersection(self) -> IntersectionRef | None:
        """The matched intersection's IntersectionReferenceID (None: no match)."""
        if self.intersection_id is None:
            return None
        return IntersectionRef(self.region, self.intersection_id)


@dataclass(frozen=True, slots=True)
class _Segments:
    """All ingress segments of one intersection; segment k runs from a (bar side) to b."""

    frame: LocalFrame
    ax: np.ndarray
    ay: np.ndarray
    dx: np.ndarray
    dy: np.ndarray
    length: np.ndarray
    along_start: np.ndarray
    width_a: np.ndarray
    width_b: np.ndarray
    t_min: np.ndarray  # < 0 on a lane's first segment: the extension past the bar
    t_max: np.ndarray  # 1 on the last segment: no match beyond the mapped lane
    bearing_deg: np.ndarray  # direction of travel, towards the bar
    lane: np.ndarray  # index into _lanes


@dataclass(frozen=True, slots=True)
class _LaneInfo:
    region: int | None
    intersection_id: int
    lane_id: int
    approach_id: int | None
    signal_group: int | None
    signal_groups: tuple[int, ...]


class MapMatcher:
    """Matches fixes against the ingress lanes of every intersection of one MapData (a
    receiver of several RSUs gives it one MapData of all the intersections it holds)."""

    def __init__(self, map_data: MapData, settings: MatcherSettings | None = None) -> None:
        self.settings = settings or MatcherSettings()
        self._lanes: list[_LaneInfo] = []
        # (intersection reference, lane) -> index into _lanes
        self._lane_index: dict[tuple[IntersectionRef, int], int] = {}
        self._by_intersection: list[_Segments] = []
        #: Why parts of the MAP could not be used (the rest still matches).
        self.problems: list[str] = []
        for intersection in map_data.intersections:
            if intersection.ref_lat_deg is None or intersection.ref_lon_deg is None:
                self.problems.append(f"intersection {intersection.id}: no reference position")
                continue
            segments = self._segments(intersection)
            if segments is not None:
                self._by_intersection.append(segments)

    def _segments(self, intersection: IntersectionGeometry) -> _Segments | None:
        rows: list[tuple[float, ...]] = []
        lanes, problems = ingress_lanes_checked(intersection)
        self.problems.extend(problems)
        for lane in lanes:
            lane_index = len(self._lanes)
            ref = IntersectionRef(lane.region, lane.intersection_id)
            self._lane_index[(ref, lane.lane_id)] = lane_index
            self._lanes.append(
                _LaneInfo(
                    region=lane.region,
                    intersection_id=lane.intersection_id,
                    lane_id=lane.lane_id,
                    approach_id=lane.approach_id,
                    signal_group=_preferred_group(lane.connections),
                    signal_groups=lane.signal_groups,
                )
            )
            along = 0.0
            n = len(lane.points_xy) - 1
            for i in range(n):
                (ax, ay), (bx, by) = lane.points_xy[i], lane.points_xy[i + 1]
                length = math.hypot(bx - ax, by - ay)
                if length < 1e-6:
                    continue
                t_min = -self.settings.past_bar_m / length if i == 0 else 0.0
                t_max = 1.0 if i == n - 1 else math.inf
                bearing = math.degrees(math.atan2(ax - bx, ay - by)) % 360.0
                wa, wb = lane.widths_m[i], lane.widths_m[min(i + 1, len(lane.widths_m) - 1)]
                rows.append(
                    (ax, ay, bx - ax, by - ay, length, along, wa, wb, t_min, t_max, bearing)
                    + (lane_index,)
                )
                along += length
        if not rows:
            return None
        cols = np.array(rows, dtype=float).T
        return _Segments(frame_of(intersection), *cols[:11], lane=cols[11].astype(int))

    def match(
        self,
        lat_deg: float | None,
        lon_deg: float | None,
        heading_deg: float | None,
        speed_mps: float | None = None,
        last: MatchResult | None = None,
    ) -> MatchResult:
        """Match one fix. `heading_deg` clockwise from north; None (unavailable) skips the
        heading test, and so does a `speed_mps` below `heading_min_speed_mps` (None: unknown,
        the heading is tested). `last`: this vehicle's previous match, which it keeps while
        the fix is within that lane's width (module docstring). A missing or non-finite
        position is answered, not raised."""
        if (
            lat_deg is None
            or lon_deg is None
            or not (math.isfinite(lat_deg) and math.isfinite(lon_deg))
        ):
            return MatchResult(False, reason=f"invalid position ({lat_deg}, {lon_deg})")
        if heading_deg is not None and not math.isfinite(heading_deg):
            heading_deg = None
        if speed_mps is not None and speed_mps < self.settings.heading_min_speed_mps:
            heading_deg = None
        if not self._by_intersection:
            return MatchResult(False, reason="the MAP has no ingress lane")
        kept = -1
        if last is not None and last.intersection is not None and last.lane_id is not None:
            kept = self._lane_index.get((last.intersection, last.lane_id), -1)
        best: MatchResult | None = None
        best_key = (True, math.inf)  # (not the kept lane, offset): the kept lane first
        near = _Nearest()
        for seg in self._by_intersection:
            fit = self._fit(seg, lat_deg, lon_deg, heading_deg)
            near.update(seg, fit)
            ok = fit.within & fit.aligned
            if not ok.any():
                continue
            keeps = ok & (seg.lane == kept) & (fit.dist <= fit.half_width)
            k = int(np.argmin(np.where(keeps if keeps.any() else ok, fit.dist, np.inf)))
            key = (not keeps.any(), float(fit.dist[k]))
            if key < best_key:
                best_key, best = key, self._result(seg, fit, k)
        return best if best is not None else self._no_match(near)

    def _fit(
        self, seg: _Segments, lat_deg: float, lon_deg: float, heading_deg: float | None
    ) -> _Fit:
        """How the fix lies against each segment of one intersection's lanes."""
        qx, qy = seg.frame.to_xy(lat_deg, lon_deg)
        rx, ry = qx - seg.ax, qy - seg.ay
        t_raw = (rx * seg.dx + ry * seg.dy) / seg.length**2
        t = np.clip(t_raw, seg.t_min, np.minimum(seg.t_max, 1.0))
        # Past the mapped end of a lane (t_raw > 1 on its last segment): no match.
        valid = t_raw <= seg.t_max
        # Along the lane: the true position, past the end of the extension too.
        t_along = np.where((seg.t_min < 0) & (t_raw < seg.t_min), t_raw, t)
        ex, ey = rx - t * seg.dx, ry - t * seg.dy
        dist = np.hypot(ex, ey)
        # Right of travel (travel runs b -> a, i.e. along -d) is positive.
        lateral = (seg.dx * ey - seg.dy * ex) / seg.length
        half_width = 0.5 * (seg.width_a + t.clip(0, 1) * (seg.width_b - seg.width_a))
        within = valid & (dist <= half_width + self.settings.lateral_margin_m)
        if heading_deg is None:
            heading_err = np.zeros_like(dist)
        else:
            heading_err = (heading_deg - seg.bearing_deg + 180.0) % 360.0 - 180.0
        aligned = np.abs(heading_err) <= self.settings.max_heading_error_deg
        return _Fit(valid, within, aligned, dist, half_width, lateral, heading_err, t_along)

    def _result(self, seg: _Segments, fit: _Fit, k: int) -> MatchResult:
        """The match on segment `k` of `seg`."""
        info = self._lanes[int(seg.lane[k])]
        return MatchResult(
            on_ingress=True,
            intersection_id=info.intersection_id,
            region=info.region,
            lane_id=info.lane_id,
            approach_id=info.approach_id,
            signal_group=info.signal_group,
            signal_groups=info.signal_groups,
            distance_to_stop_bar_m=float(seg.along_start[k] + fit.t_along[k] * seg.length[k]),
            lateral_offset_m=float(fit.lateral[k]),
            heading_error_deg=float(fit.heading_err[k]),
        )

    def _no_match(self, near: _Nearest) -> MatchResult:
        """Why no lane matched: the best aligned lane within reach, else the nearest."""
        if near.heading is not None:
            err, lane = near.heading
            return MatchResult(
                False,
                reason=f"heading differs by {err:.0f} deg (> "
                f"{self.settings.max_heading_error_deg:g}) from ingress lane "
                f"{self._lanes[lane].lane_id}, the best aligned within reach",
            )
        if near.lateral is not None:
            dist, lane = near.lateral
            return MatchResult(
                False,
                reason=f"not on an ingress lane: nearest is lane {self._lanes[lane].lane_id}, "
                f"{dist:.1f} m away",
            )
        return MatchResult(False, reason="not on an ingress lane: beyond every mapped lane")


@dataclass(frozen=True, slots=True)
class _Fit:
    """A fix against each segment of one intersection (arrays, one entry per segment)."""

    valid: np.ndarray
    within: np.ndarray
    aligned: np.ndarray
    dist: np.ndarray
    half_width: np.ndarray
    lateral: np.ndarray
    heading_err: np.ndarray
    t_along: np.ndarray


@dataclass
class _Nearest:
    """The lanes a fix that matches none came closest to, for the reason it gives: nearest
    across (offset m, lane index), best aligned within reach (heading error deg, lane)."""

    lateral: tuple[float, int] | None = None
    heading: tuple[float, int] | None = None

    def update(self, seg: _Segments, fit: _Fit) -> None:
        if fit.valid.any():
            k = int(np.argmin(np.where(fit.valid, fit.dist, np.inf)))
            if self.lateral is None or fit.dist[k] < self.lateral[0]:
                self.lateral = (float(fit.dist[k]), int(seg.lane[k]))
        if fit.within.any():
            k = int(np.argmin(np.where(fit.within, np.abs(fit.heading_err), np.inf)))
            if self.heading is None or abs(fit.heading_err[k]) < self.heading[0]:
                self.heading = (float(abs(fit.heading_err[k])), int(seg.lane[k]))


def _preferred_group(connections: Sequence[Connection]) -> int | None:
    """The signal group of the straight-ahead connection, else of the first one; a group 0
    (J2735's "not available") is none."""
    with_group = [c for c in connections if c.governing_group is not None]
    for c in with_group:
        if c.maneuver is not None and c.maneuver & AllowedManeuvers.STRAIGHT:
            return c.governing_group
    return with_group[0].governing_group if with_group else None
