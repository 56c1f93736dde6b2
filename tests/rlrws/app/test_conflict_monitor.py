"""The conflict monitor on hand-made SPaT sequences: conflicting greens, ends that jump,
skipped yellows, recovery once the SPaTs are consistent for `stable_s`; and the shell's
warning when it finds one."""

from __future__ import annotations

import pytest
from pydantic import ValidationError
from support.warner_inputs import (
    INTERSECTION,
    M_PER_DEG_LAT,
    REF,
    bsm_frame,
    lat_south,
    lon_east,
    shell,
    utc_at,
)

from rlrws.app.intersections import IntersectionSettings, IntersectionStore
from rlrws.app.monitor import ConflictMonitor, MonitorSettings, moved_s
from rlrws.app.settings import WarnerAppSettings
from rlrws.bus import dbc
from rlrws.common.display import NO_COLOR
from rlrws.common.types import WarningStatus
from rlrws.j2735 import (
    IntersectionRef,
    IntersectionState,
    MapData,
    MovementEvent,
    MovementPhaseState,
    MovementState,
    Spat,
    encode_frame,
)
from rlrws.j2735.geometry import LaneSpec, build_intersection_map
from rlrws.j2735.timefields import moy_and_dsecond, time_mark
from rlrws.messages.can_frames import VehicleDynamics

PROTECTED = MovementPhaseState.PROTECTED_MOVEMENT_ALLOWED
PERMISSIVE = MovementPhaseState.PERMISSIVE_MOVEMENT_ALLOWED
YELLOW = MovementPhaseState.PROTECTED_CLEARANCE
RED = MovementPhaseState.STOP_AND_REMAIN
REF_ID = IntersectionRef(None, INTERSECTION)
GROUPS = (2, 4)


def lat_north(m: float) -> float:
    return REF[0] + m / M_PER_DEG_LAT


def crossing_map() -> MapData:
    """A northbound approach (lane 1, group 2, bar 10 m south of the reference) and an
    eastbound one (lane 3, group 4, bar 10 m west): their throughs cross in the middle."""
    lon = REF[1]
    lanes = [
        LaneSpec(1, True, 1, [(lat_south(10.0), lon), (lat_south(510.0), lon)], [(15, 2)]),
        LaneSpec(15, False, 3, [(lat_north(10.0), lon), (lat_north(500.0), lon)]),
        LaneSpec(3, True, 4, [(REF[0], lon_east(-10.0)), (REF[0], lon_east(-510.0))], [(13, 4)]),
        LaneSpec(13, False, 2, [(REF[0], lon_east(10.0)), (REF[0], lon_east(500.0))]),
    ]
    return build_intersection_map(INTERSECTION, REF[0], lon, lanes)


def event(phase: MovementPhaseState, end_s: float, max_s: float | None = None) -> MovementEvent:
    """A phase ending at `end_s` (min end; max end `max_s`, else the same) on the tests' clock."""
    return MovementEvent(
        phase,
        min_end=time_mark(utc_at(end_s)),
        max_end=time_mark(utc_at(end_s if max_s is None else max_s)),
    )


def spat(now_s: float, **groups: MovementEvent) -> Spat:
    """A SPaT sent at `now_s`, each group `g<n>` with its current phase."""
    moy, ms = moy_and_dsecond(utc_at(now_s))
    states = [MovementState(int(g[1:]), [ev]) for g, ev in sorted(groups.items())]
    inter = IntersectionState(id=INTERSECTION, revision=0, states=states, moy=moy, timestamp_ms=ms)
    return Spat(intersections=[inter], timestamp_moy=moy)


class Monitored:
    """A store and a monitor fed as the shell feeds them."""

    def __init__(self, settings: MonitorSettings | None = None, with_map: bool = True) -> None:
        self.store = IntersectionStore(IntersectionSettings(max_intersections=1), 10.0)
        self.monitor = ConflictMonitor(settings)
        if with_map:
            self.store.on_map(crossing_map(), b"map", 0.0)

    def feed(self, message: Spat, now_s: float) -> str | None:
        self.store.on_spat(message, now_s)
        self.monitor.on_spat(message, now_s, self.store, utc_at(now_s))
        return self.monitor.reason(REF_ID)


def test_crossing_movements_both_protected_are_a_conflict_naming_both_groups() -> None:
    m = Monitored()
    assert m.feed(spat(0.0, g2=event(PROTECTED, 20.0), g4=event(RED, 25.0)), 0.0) is None
    why = m.feed(spat(0.1, g2=event(PROTECTED, 20.0), g4=event(PROTECTED, 25.0)), 0.1)
    assert why is not None and why.startswith("spat conflict: signal groups 2 and 4")
    assert "lane 1 -> 15" in why and "lane 3 -> 13" in why


def test_protected_against_permissive_is_a_conflict_permissive_against_permissive_is_not() -> None:
    protected = Monitored()
    why = protected.feed(spat(0.0, g2=event(PROTECTED, 9.0), g4=event(PERMISSIVE, 9.0)), 0.0)
    assert why is not None and "conflict" in why
    permissive = Monitored()
    assert (
        permissive.feed(spat(0.0, g2=event(PERMISSIVE, 9.0), g4=event(PERMISSIVE, 9.0)), 0.0)
        is None
    )


def test_conflicts_need_the_map_and_can_be_switched_off() -> None:
    both = spat(0.0, g2=event(PROTECTED, 9.0), g4=event(PROTECTED, 9.0))
    assert Monitored(with_map=False).feed(both, 0.0) is None
    assert Monitored(MonitorSettings(conflicting_greens=False)).feed(both, 0.0) is None


def test_a_conflict_degrades_until_the_spats_are_consistent_for_stable_s() -> None:
    m = Monitored(MonitorSettings(stable_s=3.0))
    m.feed(spat(0.0, g2=event(PROTECTED, 20.0), g4=event(PROTECTED, 20.0)), 0.0)
    reasons = {
        t: m.feed(spat(t, g2=event(PROTECTED, 20.0), g4=event(YELLOW, 4.0)), t)
        for t in (0.1, 1.0, 2.9, 3.0, 3.1)
    }
    assert all(reasons[t] is not None for t in (0.1, 1.0, 2.9))
    assert reasons[3.0] is None and reasons[3.1] is None
    # caught again: held again
    assert m.feed(spat(3.2, g2=event(PROTECTED, 20.0), g4=event(PROTECTED, 20.0)), 3.2)


@pytest.mark.parametrize(
    ("before", "after", "jumped"),
    [
        ((RED, 20.0, 30.0), (RED, 17.0, 30.0), "minEndTime moved 3.0 s earlier"),
        ((RED, 20.0, 30.0), (RED, 20.0, 34.0), "maxEndTime moved 4.0 s later"),
        ((PROTECTED, 20.0, 30.0), (PROTECTED, 22.0, 30.0), None),  # an actuated extension
        ((PROTECTED, 20.0, 30.0), (PROTECTED, 20.0, 26.0), None),  # the latest end nearer
        ((RED, 20.0, 30.0), (RED, 19.6, 30.4), None),  # jitter within end_jump_s
        ((YELLOW, 4.0, 4.0), (YELLOW, 6.0, 6.0), "minEndTime moved 2.0 s later"),  # fixed
        ((PROTECTED, 20.0, 20.0), (YELLOW, 24.0, 24.0), None),  # another phase
    ],
)
def test_an_end_that_breaks_its_promise_between_consecutive_spats_is_a_jump(
    before: tuple[MovementPhaseState, float, float],
    after: tuple[MovementPhaseState, float, float],
    jumped: str | None,
) -> None:
    m = Monitored(with_map=False)
    assert m.feed(spat(0.0, g2=event(*before)), 0.0) is None
    why = m.feed(spat(0.1, g2=event(*after)), 0.1)
    if jumped is None:
        assert why is None
    else:
        assert why is not None and why.startswith("spat end jump: signal group 2") and jumped in why


def test_a_red_whose_end_becomes_unknown_is_no_jump() -> None:
    """A red sent with its end, then as deployments send a red of unknown end (minEndTime at
    the SPaT's own stamp, no maxEndTime) for the rest of it: its minEndTime moves earlier,
    then along with the stamp, and promises nothing the warner uses (a red that lasts)."""
    m = Monitored(with_map=False)
    assert m.feed(spat(0.0, g2=event(RED, 35.0)), 0.0) is None
    for t in (0.1, 0.2, 0.3, 1.0):
        unknown = MovementEvent(RED, min_end=time_mark(utc_at(t)))
        assert m.feed(spat(t, g2=unknown), t) is None


def announcing(now_s: float, *events: MovementEvent) -> Spat:
    """A SPaT sent at `now_s` whose group 2 announces `events` (current first)."""
    one = spat(now_s, g2=events[0])
    inter = one.intersections[0]
    states = [MovementState(2, list(events))]
    return Spat(
        [IntersectionState(inter.id, 0, states, moy=inter.moy, timestamp_ms=inter.timestamp_ms)]
    )


def test_a_spat_announcing_a_red_right_after_a_green_skipped_its_yellow() -> None:
    m = Monitored(with_map=False)
    why = m.feed(announcing(0.0, event(PROTECTED, 5.0), event(RED, 35.0)), 0.0)
    assert why is not None and why.startswith("spat skipped yellow: signal group 2")
    assert "announces stop-And-Remain right after protected-Movement-Allowed" in why
    through = Monitored(with_map=False)
    listed = (event(PROTECTED, 5.0), event(YELLOW, 9.0), event(RED, 35.0))
    assert through.feed(announcing(0.0, *listed), 0.0) is None
    off = Monitored(MonitorSettings(min_yellow_s=None), with_map=False)
    assert off.feed(announcing(0.0, event(PROTECTED, 5.0), event(RED, 35.0)), 0.0) is None


def test_time_marks_move_across_the_top_of_the_hour_and_unknown_ones_not_at_all() -> None:
    assert moved_s(35_990, 5) == pytest.approx(1.5)
    assert moved_s(5, 35_990) == pytest.approx(-1.5)
    assert moved_s(36_001, 100) is None and moved_s(100, 36_111) is None
    # the tests' clock crosses the hour at t = 5 s: an end that holds there is no jump
    m = Monitored(with_map=False)
    for t in (4.8, 4.9, 5.0, 5.1):
        assert m.feed(spat(t, g2=event(RED, 12.0)), t) is None


def test_an_end_jump_check_can_be_switched_off() -> None:
    m = Monitored(MonitorSettings(end_jump_s=None), with_map=False)
    m.feed(spat(0.0, g2=event(RED, 20.0)), 0.0)
    assert m.feed(spat(0.1, g2=event(RED, 10.0)), 0.1) is None


def test_a_green_straight_to_red_skipped_its_yellow() -> None:
    m = Monitored(with_map=False)
    m.feed(spat(0.0, g2=event(PROTECTED, 0.1)), 0.0)
    why = m.feed(spat(0.1, g2=event(RED, 30.0)), 0.1)
    assert why is not None and why.startswith("spat skipped yellow: signal group 2")
    assert "protected-Movement-Allowed to stop-And-Remain" in why


def test_a_green_through_its_yellow_or_after_a_long_gap_did_not_skip_it() -> None:
    m = Monitored(with_map=False)
    for t, ev in (
        (0.0, event(PERMISSIVE, 0.1)),
        (0.1, event(YELLOW, 4.1)),
        (4.1, event(RED, 30.0)),
    ):
        assert m.feed(spat(t, g2=ev), t) is None
    gap = Monitored(with_map=False)
    gap.feed(spat(0.0, g2=event(PROTECTED, 1.0)), 0.0)
    assert gap.feed(spat(3.0, g2=event(RED, 30.0)), 3.0) is None  # a yellow fits in 3 s
    off = Monitored(MonitorSettings(min_yellow_s=None), with_map=False)
    off.feed(spat(0.0, g2=event(PROTECTED, 0.1)), 0.0)
    assert off.feed(spat(0.1, g2=event(RED, 30.0)), 0.1) is None


def test_a_spat_the_store_refused_is_not_checked_and_nothing_is_held_for_it() -> None:
    m = Monitored(with_map=False)  # the store holds one intersection
    m.feed(spat(0.0, g2=event(RED, 20.0)), 0.0)
    other = spat(0.1, g2=event(PROTECTED, 20.0))
    other = Spat(
        intersections=[IntersectionState(id=99, revision=0, states=other.intersections[0].states)]
    )
    m.feed(other, 0.1)
    assert m.monitor.reason(IntersectionRef(None, 99)) is None
    assert m.feed(spat(0.2, g2=event(RED, 20.0)), 0.2) is None


def test_the_settings_are_the_warners_and_refuse_nonsense() -> None:
    app = WarnerAppSettings.model_validate(
        {"node": {"name": "w"}, "monitor": {"end_jump_s": 1.0, "stable_s": 0.0}}
    )
    assert app.monitor == MonitorSettings(end_jump_s=1.0, stable_s=0.0)
    for bad in ({"end_jump_s": 0.0}, {"min_yellow_s": -1.0}, {"stable": 1.0}):
        with pytest.raises(ValidationError):
            MonitorSettings.model_validate(bad)


def test_the_shell_warns_degraded_uncoloured_naming_the_two_groups() -> None:
    """The ego on group 2's approach, its green protected and the crossing group 4 too."""
    s = shell()
    now_s = 1.0
    s.on_v2x(encode_frame(crossing_map()), now_s)
    both = spat(now_s, g2=event(PROTECTED, now_s + 8.0), g4=event(PROTECTED, now_s + 8.0))
    s.on_v2x(encode_frame(both), now_s)
    s.on_gnss(bsm_frame(110.0, 12.0), now_s)
    s.on_can(dbc.encode(VehicleDynamics(11.5, -1.25, True)), now_s)
    s.predict(now_s)
    cycle = s.warn(now_s)
    assert cycle.output.status is WarningStatus.DEGRADED and cycle.output.color == NO_COLOR
    assert cycle.reason.startswith("spat conflict: signal groups 2 and 4")
    assert s.counters["inconsistent"] == 1
    # group 4 goes to its yellow: consistent, but trusted again only after stable_s (2 s)
    later = now_s + 0.1
    clearing = spat(later, g2=event(PROTECTED, now_s + 8.0), g4=event(YELLOW, now_s + 3.0))
    s.on_v2x(encode_frame(clearing), later)
    assert s.warn(later).output.status is WarningStatus.DEGRADED
    recovered = now_s + 3.2
    red = spat(recovered, g2=event(PROTECTED, now_s + 8.0), g4=event(RED, now_s + 20.0))
    s.on_v2x(encode_frame(red), recovered)
    s.on_gnss(bsm_frame(110.0 - 12.0 * 3.2, 12.0), recovered)
    s.on_can(dbc.encode(VehicleDynamics(11.5, -1.25, True)), recovered)
    s.predict(recovered)
    assert s.warn(recovered).output.status is WarningStatus.OK
