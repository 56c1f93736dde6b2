"""Properties of the RSU kinds of SPaT and MAP as deployments send them, on any
typed SPaT: what each does to the movements it targets, that it leaves every other movement
as it was, and that outside its window the message is the very object it was given."""

from __future__ import annotations

import dataclasses
from datetime import UTC, datetime, timedelta
from typing import Any

import pytest
from hypothesis import given
from hypothesis import strategies as st
from support.one_lane import GEOMETRY

from rlrws.j2735 import (
    IntersectionState,
    MovementEvent,
    MovementPhaseState,
    MovementState,
    Spat,
)
from rlrws.j2735.timefields import TENTHS_PER_HOUR, time_mark
from rlrws.messages.faults import KINDS, RSU, FaultSpec
from rsu_sim.faults import CLEARANCE, PERMITTED, RED, EndJump, RsuContext
from rsu_sim.mapdata import build_map

T0 = datetime(2026, 6, 1, 12, 0, 0, tzinfo=UTC)
START_S, END_S = 1.0, 2.0
CTX = RsuContext(lambda t_s: T0 + timedelta(seconds=t_s), 7)
NEW_SPAT_KINDS = (
    "spat-end-unknown",
    "spat-min-above-max",
    "spat-end-jump",
    "spat-conflicting-green",
    "spat-skip-yellow",
)

time_marks = st.one_of(st.none(), st.integers(0, 36111))
events = st.builds(
    MovementEvent,
    phase=st.sampled_from(list(MovementPhaseState)),
    min_end=time_marks,
    max_end=time_marks,
    likely_time=time_marks,
    confidence=st.one_of(st.none(), st.integers(0, 15)),
)


@st.composite
def spats(draw: st.DrawFn) -> Spat:
    groups = draw(st.lists(st.integers(1, 8), min_size=1, max_size=5, unique=True))
    states = [
        MovementState(signal_group=g, events=draw(st.lists(events, min_size=0, max_size=4)))
        for g in groups
    ]
    moy = draw(st.one_of(st.none(), st.integers(0, 525599)))  # a minute of every year
    inter = IntersectionState(
        id=7, revision=0, states=states, moy=moy, timestamp_ms=draw(st.integers(0, 59999))
    )
    return Spat(intersections=[inter], timestamp_moy=moy)


def build(kind: str, target: int | None = None, **params: Any) -> Any:
    spec = FaultSpec(
        kind=kind, start_s=START_S, duration_s=END_S - START_S, target=target, params=params
    )
    return KINDS.build(spec, CTX, at=(RSU,))


def by_group(s: Spat) -> dict[int, MovementState]:
    return {m.signal_group: m for m in s.intersections[0].states}


def tenths(offset_s: float) -> int:
    return round(offset_s * 10) % TENTHS_PER_HOUR


@pytest.mark.parametrize("kind", NEW_SPAT_KINDS)
@given(s=spats(), t_s=st.sampled_from([0.0, 0.99, END_S, 30.0]))
def test_outside_its_window_a_kind_returns_the_spat_it_was_given(
    kind: str, s: Spat, t_s: float
) -> None:
    assert build(kind).spat(s, t_s) is s


@given(s=spats(), during=st.sampled_from(["red", "always"]), before_s=st.sampled_from([0, 0.3]))
def test_end_unknown_stamps_the_current_end_and_drops_max_and_likely(
    s: Spat, during: str, before_s: float
) -> None:
    out = by_group(build("spat-end-unknown", during=during, before_s=before_s).spat(s, 1.5))
    inter = s.intersections[0]
    if inter.moy is None:  # no stamp of its own: the send time
        stamp_tm = time_mark(CTX.utc_at(1.5))
    else:  # the minute in the hour, the tenth in the minute
        stamp_tm = (inter.moy % 60) * 600 + round((inter.timestamp_ms or 0) / 100)
    stamp_tm = (stamp_tm - tenths(before_s)) % TENTHS_PER_HOUR
    for sg, was in by_group(s).items():
        now = out[sg]
        if not was.events or (during == "red" and was.events[0].phase not in RED):
            assert now == was
            continue
        assert now.events[0] == dataclasses.replace(
            was.events[0], min_end=stamp_tm, max_end=None, likely_time=None, confidence=None
        )
        assert now.events[1:] == was.events[1:]


@given(s=spats(), target=st.one_of(st.none(), st.integers(1, 8)), by_s=st.floats(0.1, 1799))
def test_min_above_max_sends_the_max_end_by_s_before_a_known_min_end(
    s: Spat, target: int | None, by_s: float
) -> None:
    out = by_group(build("spat-min-above-max", target, by_s=by_s).spat(s, 1.5))
    for sg, was in by_group(s).items():
        now = out[sg]
        min_end = was.events[0].min_end if was.events else None
        if target not in (None, sg) or min_end is None or min_end >= TENTHS_PER_HOUR:
            assert now == was
            continue
        first, was_first = now.events[0], was.events[0]
        assert first.max_end is not None
        assert (min_end - first.max_end) % TENTHS_PER_HOUR == tenths(by_s)
        assert dataclasses.replace(first, max_end=was_first.max_end) == was_first
        assert now.events[1:] == was.events[1:]


@given(
    jump_s=st.floats(0.1, 60),
    direction=st.sampled_from(["alternate", "later", "earlier"]),
    step=st.integers(1, 500),
)
def test_every_end_jump_is_jump_s(jump_s: float, direction: str, step: int) -> None:
    fault = build("spat-end-jump", jump_s=jump_s, direction=direction)
    assert isinstance(fault, EndJump)
    assert abs(fault.offset_s(1)) == pytest.approx(jump_s)  # the window's first SPaT jumps
    assert abs(fault.offset_s(step + 1) - fault.offset_s(step)) == pytest.approx(jump_s)


@given(s=spats(), every=st.integers(1, 4), n=st.integers(1, 12))
def test_end_jump_moves_only_the_current_event_once_every_n_spats(
    s: Spat, every: int, n: int
) -> None:
    fault = build("spat-end-jump", every_spats=every, direction="later", jump_s=1.0)
    out = by_group([fault.spat(s, 1.5) for _ in range(n)][-1])
    offset = tenths(((n - 1) // every + 1) * 1.0)
    for sg, was in by_group(s).items():
        now = out[sg]
        assert now.events[1:] == was.events[1:] and len(now.events) == len(was.events)
        if not was.events:
            continue
        for f in ("min_end", "max_end", "likely_time"):
            before, after = getattr(was.events[0], f), getattr(now.events[0], f)
            if before is None or before >= TENTHS_PER_HOUR:
                assert after == before
            else:
                assert (after - before) % TENTHS_PER_HOUR == offset


@given(
    s=spats(),
    pair=st.lists(st.integers(1, 8), min_size=2, max_size=2, unique=True),
    state=st.sampled_from(PERMITTED),
)
def test_conflicting_green_makes_both_permitted_when_one_is(
    s: Spat, pair: list[int], state: MovementPhaseState
) -> None:
    out = by_group(build("spat-conflicting-green", groups=pair, state=state).spat(s, 1.5))
    was = by_group(s)

    def permitted(groups: dict[int, MovementState], sg: int) -> bool:
        return sg in groups and bool(groups[sg].events) and groups[sg].events[0].phase in PERMITTED

    one = [sg for sg in pair if permitted(was, sg)]
    changed = {sg for sg in was if out[sg] != was[sg]}
    if len(one) == 1 and all(sg in was and was[sg].events for sg in pair):
        (other,) = set(pair) - set(one)
        assert changed == {other} and out[other].events[0].phase is state
        assert out[other].events[0] == dataclasses.replace(was[other].events[0], phase=state)
        assert out[other].events[1:] == was[other].events[1:]
    else:
        assert not changed


@given(s=spats(), target=st.one_of(st.none(), st.integers(1, 8)))
def test_skip_yellow_leaves_no_clearance_and_every_other_event_in_order(
    s: Spat, target: int | None
) -> None:
    out = by_group(build("spat-skip-yellow", target).spat(s, 1.5))
    for sg, was in by_group(s).items():
        now = out[sg]
        if target is not None and sg != target:
            assert now == was
            continue
        kept = [e for e in was.events if e.phase not in CLEARANCE]
        if was.events and was.events[-1].phase in CLEARANCE:
            kept.append(MovementEvent(phase=MovementPhaseState.STOP_AND_REMAIN))
        assert now.events == kept


def test_signal_group_zero_keeps_the_map_before_its_window_and_the_truth_after() -> None:
    clean = build_map(GEOMETRY)
    fault = build("map-signal-group-zero", 2)
    assert fault.map(clean, 0.5) is clean
    during = fault.map(clean, 1.5)
    assert {c.signal_group for ln in during.intersections[0].lanes for c in ln.connections} == {0}
    after = fault.map(clean, END_S)
    assert after.intersections[0].lanes == clean.intersections[0].lanes
    assert after.msg_issue_revision == clean.msg_issue_revision + 2
