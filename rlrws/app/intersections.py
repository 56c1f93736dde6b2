"""SPaT and MAP per intersection: what the warner holds of every RSU it hears.

An OBU hears several RSUs at once (the next intersection down the road, one beside it), and
their SPaTs and MAPs interleave on one key. Each is kept per IntersectionReferenceID (region
and id): a MAP replaces only its own intersection's MAP (`map_change` decides whether it may),
a SPaT only its own intersection's SPaT. The MAP lanes of every held intersection go into one
matcher, so the ego is matched against all of them and its match names the intersection whose
SPaT the warner uses; another RSU in range changes nothing about that.

Memory is bounded: at most `max_intersections` of each, and an intersection not heard for
`max_age_s` is forgotten. A full store takes no new intersection while every one it holds is
still heard (a flood of made-up ids cannot push out the one the RSU keeps sending); a newcomer
gets in once an old one has gone quiet.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Generic, TypeVar

from pydantic import ConfigDict, Field

from rlrws.app.plausibility import map_change
from rlrws.common.settings_file import StrictNumbers
from rlrws.j2735 import IntersectionRef, MapData, Spat
from rlrws.j2735.matching import MapMatcher, MatcherSettings

M = TypeVar("M", Spat, MapData)


class IntersectionSettings(StrictNumbers):
    """How many intersections the warner holds at once, and for how long unheard."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    max_intersections: int = Field(
        8, ge=1, description="intersections whose SPaT (and, apart, whose MAP) are held at once"
    )
    max_age_s: float = Field(
        60.0, gt=0, description="an intersection not heard for this long is forgotten"
    )


@dataclass(frozen=True, slots=True)
class Heard(Generic[M]):
    """The last message of one intersection (a SPaT or MAP holding only that intersection)
    and when it arrived."""

    message: M
    arrived_s: float


class _Held(Generic[M]):
    """One kind of message per intersection, bounded: `room_for` says why a newcomer is refused."""

    def __init__(self, settings: IntersectionSettings) -> None:
        self._settings = settings
        self.by_ref: dict[IntersectionRef, Heard[M]] = {}

    def expire(self, now_s: float) -> bool:
        """Forget what was not heard within `max_age_s`; True if anything went."""
        limit_s = self._settings.max_age_s
        kept = {r: h for r, h in self.by_ref.items() if now_s - h.arrived_s <= limit_s}
        gone = len(kept) < len(self.by_ref)
        self.by_ref = kept
        return gone

    def room_for(self, ref: IntersectionRef, now_s: float) -> str | None:
        """Why `ref` cannot be held now (None: it can)."""
        if ref in self.by_ref or len(self.by_ref) < self._settings.max_intersections:
            return None
        self.expire(now_s)
        if len(self.by_ref) < self._settings.max_intersections:
            return None
        return (
            f"intersection {ref} not held: {len(self.by_ref)} intersections heard within "
            f"{self._settings.max_age_s:g} s already"
        )

    def latest(self) -> Heard[M] | None:
        return max(self.by_ref.values(), key=lambda h: h.arrived_s, default=None)


class IntersectionStore:
    """The SPaT and MAP of each intersection heard, and the matcher over all held MAPs.

    `map_max_age_s`: a MAP older than this no longer counts as repeated, so any other MAP of
    its intersection may replace it (a corrupted or replayed MAP heard once cannot lock the
    RSU's real one out)."""

    def __init__(
        self,
        settings: IntersectionSettings,
        map_max_age_s: float,
        matcher: MatcherSettings | None = None,
    ) -> None:
        self._spats: _Held[Spat] = _Held(settings)
        self._maps: _Held[MapData] = _Held(settings)
        self._map_max_age_s = map_max_age_s
        self._matcher_settings = matcher
        self._matcher: MapMatcher | None = None
        self._frames: dict[bytes, tuple[IntersectionRef, ...]] = {}  # held MAPs' frames
        self._max_frames = settings.max_intersections

    # --- inputs ---------------------------------------------------------------------------

    def on_spat(self, spat: Spat, now_s: float) -> list[str]:
        """Hold each intersection's state; why any was refused (the others are held)."""
        refused = []
        for state in spat.intersections:
            why = self._spats.room_for(state.ref, now_s)
            if why is not None:
                refused.append(why)
                continue
            alone = dataclasses.replace(spat, intersections=[state])
            self._spats.by_ref[state.ref] = Heard(alone, now_s)
        return refused

    def map_repeated(self, frame: bytes, now_s: float) -> bool:
        """True if `frame` is, byte for byte, a MAP frame already held (an RSU repeats the
        same bytes every second): its intersections count as heard now, nothing to decode."""
        refs = self._frames.get(frame)
        if refs is None:
            return False
        for ref in refs:
            self._maps.by_ref[ref] = Heard(self._maps.by_ref[ref].message, now_s)
        return True

    def on_map(self, msg: MapData, frame: bytes, now_s: float) -> tuple[bool, list[str]]:
        """Hold each intersection's geometry that may replace the one held: (whether any
        geometry changed, why any was refused)."""
        refused: list[str] = []
        changed: set[IntersectionRef] = set()
        for geometry in msg.intersections:
            ref = geometry.ref
            alone = dataclasses.replace(msg, intersections=[geometry])
            held = self._maps.by_ref.get(ref)
            repeated = held is not None and now_s - held.arrived_s <= self._map_max_age_s
            why = map_change(held.message if held and repeated else None, alone)
            if why is None:
                why = self._maps.room_for(ref, now_s)
            if why is not None:
                refused.append(f"intersection {ref}: {why}" if held else why)
                continue
            if held is None or held.message != alone:
                changed.add(ref)
            self._maps.by_ref[ref] = Heard(alone, now_s)
        if changed:
            self._matcher = None
        refs = tuple(g.ref for g in msg.intersections)
        self._forget_frames(frozenset(changed) | frozenset(refs))
        if not refused and refs:
            self._frames[frame] = refs
        return bool(changed), refused

    def expire(self, now_s: float) -> None:
        """Forget intersections not heard within `max_age_s`."""
        self._spats.expire(now_s)
        if self._maps.expire(now_s):
            self._matcher = None
            self._forget_frames()

    def _forget_frames(self, refs: frozenset[IntersectionRef] = frozenset()) -> None:
        """Keep only the frames of MAPs held as they are: none naming an intersection no
        longer held or one in `refs` (changed since), at most `max_intersections`."""
        held = self._maps.by_ref
        kept = [
            (f, rs)
            for f, rs in self._frames.items()
            if all(r in held for r in rs) and refs.isdisjoint(rs)
        ]
        self._frames = dict(kept[-self._max_frames :])

    # --- what the warner uses -------------------------------------------------------------

    @property
    def matcher(self) -> MapMatcher | None:
        """One matcher over the lanes of every held MAP (None: no MAP held), in the order the
        intersections were first heard; rebuilt only when a MAP changed or went."""
        if self._matcher is None and self._maps.by_ref:
            geometries = [g for h in self._maps.by_ref.values() for g in h.message.intersections]
            self._matcher = MapMatcher(MapData(intersections=geometries), self._matcher_settings)
        return self._matcher

    def spat(self, ref: IntersectionRef | None) -> Heard[Spat] | None:
        """The intersection's last SPaT; `ref` None: the last SPaT of any intersection."""
        return self._spats.latest() if ref is None else self._spats.by_ref.get(ref)

    def map(self, ref: IntersectionRef | None) -> Heard[MapData] | None:
        """The intersection's MAP; `ref` None: the MAP heard last of any intersection."""
        return self._maps.latest() if ref is None else self._maps.by_ref.get(ref)

    @property
    def held(self) -> tuple[int, int]:
        """How many intersections have a SPaT and how many a MAP held."""
        return len(self._spats.by_ref), len(self._maps.by_ref)
