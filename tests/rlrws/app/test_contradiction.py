"""The conflict monitor's contradiction rule on hand-made SPaT streams: a second sender beside
the real one (red and green every 10 ms, a green beside a real yellow, stamps on another
clock, no stamps) is found naming the group; a real phase change, a change sent twice a few
ms apart, a duplicated, delayed or reordered stream is not; and the shell's warning."""

from __future__ import annotations

import itertools

import pytest
from pydantic import ValidationError
from support.warner_inputs import (
    INTERSECTION,
    bsm_frame,
    map_frame,
    shell,
    spat_of,
    tm_at,
    utc_at,
)

from rlrws.app.contradiction import MAX_HELD, OwnTimeOrder, own_time_s
from rlrws.app.intersections import IntersectionSettings, IntersectionStore
from rlrws.app.monitor import ConflictMonitor, MonitorSettings
from rlrws.app.settings import WarnerAppSettings
from rlrws.bus import dbc
from rlrws.common.display import NO_COLOR
from rlrws.common.types import WarningStatus
from rlrws.j2735 import (
    IntersectionRef,
    IntersectionState,
    MovementEvent,
    MovementPhaseState,
    MovementState,
    Spat,
)
from rlrws.j2735.timefields import moy_and_dsecond
from rlrws.messages.can_frames import VehicleDynamics

GREEN = MovementPhaseState.PROTECTED_MOVEMENT_ALLOWED
YELLOW = MovementPhaseState.PROTECTED_CLEARANCE
RED = MovementPhaseState.STOP_AND_REMAIN
UNAVAILABLE = MovementPhaseState.UNAVAILABLE
REF_ID = IntersectionRef(None, INTERSECTION)
END_S = {GREEN: 30.0, YELLOW: 3.0, RED: 40.0, UNAVAILABLE: None}  # each state's fixed end
REAL_LAG_S = 0.15  # the rig's link


def sent(
    state: MovementPhaseState, stamped_s: float | None, group: int = 2, end_s: float | None = None
) -> Spat:
    """A SPaT whose group shows `state` ending at `end_s` (None: its fixed end), stamped
    `stamped_s` (None: no time stamp of its own)."""
    end_s = END_S[state] if end_s is None else end_s
    tm = None if end_s is None else tm_at(end_s)
    states = [MovementState(group, [MovementEvent(state, min_end=tm, max_end=tm)])]
    moy, ms = moy_and_dsecond(utc_at(stamped_s)) if stamped_s is not None else (None, None)
    inter = IntersectionState(INTERSECTION, revision=0, states=states, moy=moy, timestamp_ms=ms)
    return Spat(intersections=[inter], timestamp_moy=moy)


def hear(order: OwnTimeOrder, t_s: float, state: MovementPhaseState) -> str | None:
    """Group 2 in `state` (no end times), stamped and arrived at `t_s`, as the monitor
    hands it on."""
    order.expire(t_s)
    return order.heard(t_s, {2: MovementEvent(state)}, t_s)


class Monitored:
    """A store and a monitor fed as the shell feeds them (no MAP: no conflicting greens)."""

    def __init__(self, settings: MonitorSettings | None = None) -> None:
        self.store = IntersectionStore(IntersectionSettings(), 10.0)
        self.monitor = ConflictMonitor(settings)

    def feed(self, message: Spat, now_s: float) -> str | None:
        self.store.on_spat(message, now_s)
        self.monitor.on_spat(message, now_s, self.store, utc_at(now_s))
        return self.monitor.reason(REF_ID)

    def stream(self, arrivals: list[tuple[float, Spat]]) -> list[str | None]:
        """Each reason after each SPaT, fed in the order of arrival."""
        return [self.feed(m, t) for t, m in sorted(arrivals, key=lambda a: a[0])]


def real(state_at: dict[float, MovementPhaseState], until_s: float) -> list[tuple[float, Spat]]:
    """A real RSU's SPaTs every 0.1 s up to `until_s`, each group state from the latest key
    of `state_at` not after its time, arriving `REAL_LAG_S` after its stamp."""
    out = []
    for k in range(round(until_s / 0.1) + 1):
        t = k * 0.1
        state = state_at[max(s for s in state_at if s <= t + 1e-9)]
        out.append((t + REAL_LAG_S, sent(state, t)))
    return out


def forged(
    state: MovementPhaseState, until_s: float, lag_s: float | None
) -> list[tuple[float, Spat]]:
    """A second sender's SPaTs every 10 ms, stamped `lag_s` before their arrival (negative:
    ahead; None: no stamp)."""
    out = []
    for k in range(round(until_s / 0.01) + 1):
        arrived_s = 0.005 + k * 0.01
        out.append((arrived_s, sent(state, None if lag_s is None else arrived_s - lag_s)))
    return out


def test_red_and_green_alternating_every_10_ms_is_a_contradiction_naming_the_group() -> None:
    m = Monitored()
    reasons = m.stream([(k * 0.01, sent(GREEN if k % 2 else RED, k * 0.01)) for k in range(20)])
    assert reasons[:2] == [None, None]  # a red, then a green: a change, nothing more yet
    assert all(r is not None for r in reasons[2:])
    assert reasons[2] == (
        "spat contradiction: signal group 2 stop-And-Remain, then protected-Movement-Allowed, "
        "then stop-And-Remain again in SPaTs stamped 0.02 s apart (in their own time order: "
        "a second sender)"
    )


@pytest.mark.parametrize("lag_s", [-0.5, 0.0, 0.5, 1.0, None])
def test_a_green_beside_a_real_yellow_is_found_whatever_clock_it_stamps_by(
    lag_s: float | None,
) -> None:
    """The second sender's stamps anywhere the shell accepts them (0.5 s ahead of arrival to
    1 s behind) or none: the real yellow lands among its greens. Without the rule no other
    check sees it (a yellow and a green at once is no skipped yellow, no end jump)."""
    arrivals = real({0.0: YELLOW}, 2.0) + forged(GREEN, 2.0, lag_s)
    found = [r for r in Monitored().stream(arrivals) if r is not None]
    assert found and all(r.startswith("spat contradiction: signal group 2") for r in found)
    assert "protected-clearance" in found[0] and "protected-Movement-Allowed" in found[0]
    unruled = Monitored(MonitorSettings(contradiction_window_s=None))
    assert set(unruled.stream(arrivals)) == {None}


def test_a_real_phase_change_sent_again_a_few_ms_later_is_no_contradiction() -> None:
    """Green, yellow at 1.0 s (and a SPaT on the change 3 ms later), red at 4.0 s."""
    arrivals = real({0.0: GREEN, 1.0: YELLOW, 4.0: RED}, 6.0)
    arrivals.append((1.003 + REAL_LAG_S, sent(YELLOW, 1.003)))
    assert set(Monitored().stream(arrivals)) == {None}


def test_a_reordered_duplicated_or_delayed_real_stream_is_no_contradiction() -> None:
    """The SPaTs around each change arrive out of order (the red stamped 0.9 s after the
    green of 1.0 s, the green of 1.9 s after the yellow of 2.0 s, the yellow of 4.9 s after
    the red of 5.0 s), some twice: in arrival order green, red, green (a skipped yellow if
    judged so); in their own time order as the controller showed."""
    sent_in_order = real({0.0: RED, 1.0: GREEN, 2.0: YELLOW, 5.0: RED}, 6.0)
    late_s = {9: 0.15, 19: 0.3, 49: 0.25}  # by the SPaT's number
    arrivals = [(t + late_s.get(k, 0.0), m) for k, (t, m) in enumerate(sent_in_order)]
    arrivals += [(t + 0.02, m) for t, m in sent_in_order[::3]]  # copies
    in_arrival_order = [m for _, m in sorted(arrivals, key=lambda a: a[0])]
    states = [m.intersections[0].states[0].events[0].phase for m in in_arrival_order]
    flips = {(a, b) for a, b in itertools.pairwise(states) if a is not b}
    assert {(GREEN, RED), (YELLOW, GREEN), (RED, YELLOW)} <= flips  # reordered, as said
    assert set(Monitored().stream(arrivals)) == {None}


@pytest.mark.parametrize("lag_s", [-0.5, 1.0])
def test_the_same_state_with_other_ends_beside_the_real_one_is_an_end_jump(lag_s: float) -> None:
    """A second sender's red ending 10 s after the real red's, stamped ahead of or behind the
    real SPaTs: in own time order its ends and the real ones alternate, and the later end of
    a red moved earlier breaks its promise. Stamped behind, every one of its SPaTs is late
    (stamped before the newest held) and judged against its neighbours in own time order."""
    real_red = real({0.0: RED}, 2.0)
    other = [  # every 10 ms from 0.5 s on: the real stream is heard first
        (t, sent(RED, t - lag_s, end_s=END_S[RED] + 10.0))
        for t in (0.505 + k * 0.01 for k in range(150))
    ]
    found = {r for r in Monitored().stream(real_red + other) if r is not None}
    assert found and all(r.startswith("spat end jump: signal group 2") for r in found)


def test_a_return_after_the_window_is_a_new_cycle_within_it_a_contradiction() -> None:
    window = MonitorSettings(contradiction_window_s=1.5)
    later = [(0.0, sent(GREEN, 0.0)), (0.5, sent(YELLOW, 0.5)), (2.1, sent(GREEN, 2.1))]
    assert set(Monitored(window).stream(later)) == {None}
    within = [(0.0, sent(GREEN, 0.0)), (0.5, sent(YELLOW, 0.5)), (1.4, sent(GREEN, 1.4))]
    assert Monitored(window).stream(within)[-1] is not None


def test_unavailable_contradicts_nothing() -> None:
    arrivals = [(t, sent(GREEN if k % 2 else UNAVAILABLE, t)) for k, t in enumerate((0, 0.1, 0.2))]
    arrivals += [(0.3, sent(GREEN, 0.3))]
    assert set(Monitored().stream(arrivals)) == {None}


def test_two_groups_are_judged_apart_and_another_intersection_never_meets_this_one() -> None:
    m = Monitored()
    other = IntersectionState(INTERSECTION + 1, 0, sent(RED, 0.05).intersections[0].states)
    assert m.feed(sent(GREEN, 0.0), 0.0) is None
    assert m.feed(Spat([other]), 0.05) is None
    assert m.feed(sent(RED, 0.1, group=4), 0.1) is None
    assert m.feed(sent(GREEN, 0.2), 0.2) is None


def test_a_spat_without_a_dsecond_is_ordered_by_its_arrival() -> None:
    stamped = sent(RED, 3.0)
    assert own_time_s(stamped, stamped.intersections[0], utc_at(3.4)) == utc_at(3.0).timestamp()
    for unstamped in (
        sent(RED, None),
        Spat([IntersectionState(1, 0, [], moy=5, timestamp_ms=65_535)]),
    ):
        arrived = utc_at(3.4)
        assert own_time_s(unstamped, unstamped.intersections[0], arrived) == arrived.timestamp()


def test_at_most_max_held_spats_are_held_the_earliest_arrivals_forgotten() -> None:
    """A red, then greens: a red again is a return while the first red is held, and no
    longer once `MAX_HELD` SPaTs arrived after it (all within the window)."""
    for greens, returns in ((MAX_HELD - 2, True), (MAX_HELD - 1, False)):
        order = OwnTimeOrder(window_s=1.5)
        assert hear(order, 0.0, RED) is None
        for k in range(greens):
            assert hear(order, 1e-4 * (k + 1), GREEN) is None
        assert (hear(order, 0.9, RED) is not None) is returns


def test_after_a_contradiction_the_window_starts_again_from_it() -> None:
    order = OwnTimeOrder(window_s=1.5)
    hear(order, 0.0, RED)
    hear(order, 0.01, GREEN)
    assert hear(order, 0.02, RED) is not None
    assert hear(order, 0.03, GREEN) is None  # a red, then a green: a change
    assert hear(order, 0.04, RED) is not None


def test_the_window_is_a_setting_of_the_warner_bounded_by_its_argument() -> None:
    app = WarnerAppSettings.model_validate(
        {"node": {"name": "w"}, "monitor": {"contradiction_window_s": 1.0}}
    )
    assert app.monitor.contradiction_window_s == 1.0
    for bad in (0.0, -1.0, 2.5):
        with pytest.raises(ValidationError, match="contradiction_window_s"):
            MonitorSettings(contradiction_window_s=bad)


@pytest.mark.parametrize("real_state", [RED, YELLOW])
def test_the_shell_warns_degraded_uncoloured_naming_the_group(
    real_state: MovementPhaseState,
) -> None:
    """The ego approaching group 2; its real SPaT every 0.1 s, a second sender's green every
    10 ms in between. Without the second sender the same warning is ok."""

    def frame(state: MovementPhaseState, t_s: float) -> bytes:
        end_s = END_S[state]
        assert end_s is not None
        return spat_of(t_s, [MovementEvent(state, min_end=tm_at(end_s), max_end=tm_at(end_s))])

    def warned(with_forger: bool) -> tuple[WarningStatus, str, str, int]:
        s = shell()
        s.on_v2x(map_frame(), 0.0)
        for k in range(101):
            t_s = k * 0.01
            if k % 10 == 0:
                s.on_v2x(frame(real_state, t_s), t_s)
            elif with_forger:
                s.on_v2x(frame(GREEN, t_s), t_s)
        s.on_gnss(bsm_frame(110.0, 12.0), 1.0)
        s.on_can(dbc.encode(VehicleDynamics(11.5, -1.25, True)), 1.0)
        s.predict(1.0)
        cycle = s.warn(1.0)
        return cycle.output.status, cycle.output.color, cycle.reason, s.counters["inconsistent"]

    status, color, reason, inconsistent = warned(with_forger=True)
    assert status is WarningStatus.DEGRADED and color == NO_COLOR and inconsistent == 1
    assert reason.startswith("spat contradiction: signal group 2")
    assert warned(with_forger=False)[0] is WarningStatus.OK


def test_a_spat_repeating_the_newest_stamp_is_compared_with_the_newest() -> None:
    """A sender whose stamps repeat (a coarse clock): a green, then a red stamped the same
    instant is a skipped yellow as in arrival order; a copy is nothing."""
    m = Monitored()
    assert m.feed(sent(GREEN, 1.0), 1.1) is None
    assert m.feed(sent(GREEN, 1.0), 1.15) is None
    why = m.feed(sent(RED, 1.0), 1.2)
    assert why is not None and why.startswith("spat skipped yellow: signal group 2")
