"""Every RSU kind on the real encoded SPaT and MAP: in its window the decoded message shows the
fault, outside it the bytes are exactly those of the same RSU without the fault."""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Callable
from datetime import UTC, datetime, timedelta
from typing import Any

import pytest
from support.one_lane import GEOMETRY

from rlrws.bus import NodeSettings
from rlrws.j2735 import MapData, MovementPhaseState, Spat, decode_frame
from rlrws.j2735.geometry import LocalFrame
from rlrws.j2735.timefields import moy_dsecond_to_utc, time_mark
from rlrws.messages.faults import KINDS, FaultError, FaultSpec
from rsu_sim.rsu import Rsu
from rsu_sim.settings import RsuSettings

T0 = datetime(2026, 6, 1, 12, 59, 40, tzinfo=UTC)  # 20 s before the top of the hour
START_S, END_S = 3.0, 6.0
TICKS = [round(0.1 * k, 1) for k in range(1, 100)]
MAP_TICKS = [float(k) for k in range(0, 10)]
GROUP_2_RED_UNTIL_S = 30.0  # past the top of the hour


def truth(t_s: float) -> bytes:
    """Group 2 red until 30 s, then green; group 4 green until 25 s, then yellow and red;
    group 6 yellow until 8 s, then red and green."""
    groups: dict[str, Any] = {
        "2": {
            "state": "R",
            "min_end_s": GROUP_2_RED_UNTIL_S,
            "max_end_s": GROUP_2_RED_UNTIL_S + 5,
            "likely_end_s": GROUP_2_RED_UNTIL_S + 2,
            "next": [{"state": "G", "start_s": 30.0, "end_s": 60.0}],
        },
        "4": {
            "state": "G",
            "min_end_s": 25.0,
            "max_end_s": 25.0,
            "likely_end_s": 25.0,
            "next": [
                {"state": "Y", "start_s": 25.0, "end_s": 28.0},
                {"state": "R", "start_s": 28.0, "end_s": 70.0},
            ],
        },
        "6": {
            "state": "Y",
            "min_end_s": 8.0,
            "max_end_s": 8.0,
            "likely_end_s": 8.0,
            "next": [
                {"state": "R", "start_s": 8.0, "end_s": 30.0},
                {"state": "G", "start_s": 30.0, "end_s": 60.0},
            ],
        },
    }
    return json.dumps(
        {
            "t_s": t_s,
            "utc": (T0 + timedelta(seconds=t_s)).isoformat(),
            "tls_id": "C",
            "phase_index": 0,
            "ego_signal_group": 2,
            "signal_groups": groups,
        }
    ).encode()


def utc_at(t_s: float) -> datetime:
    return T0 + timedelta(seconds=t_s)


def run(*faults: dict[str, Any]) -> tuple[dict[float, bytes | None], dict[float, bytes | None]]:
    """The SPaT frames at every tick and the MAP frames at every second of one RSU."""
    specs = [FaultSpec(start_s=START_S, duration_s=END_S - START_S, seed=5, **f) for f in faults]
    settings = RsuSettings.model_validate(
        {"node": NodeSettings(name="rsu-sim"), "geometry_file": "unused.json", "faults": specs}
    )
    rsu = Rsu(settings, GEOMETRY, utc_at)
    spats, maps = {}, {}
    for t in TICKS:
        rsu.on_truth(truth(t), t)
        spats[t] = rsu.spat_frame(t)
        if t in MAP_TICKS:
            maps[t] = rsu.map_frame(t)
    for t in MAP_TICKS:
        maps.setdefault(t, rsu.map_frame(t))
    return spats, maps


CLEAN_SPAT, CLEAN_MAP = run()


def in_window(t: float) -> bool:
    return START_S <= t < END_S


def spat(frame: bytes | None) -> Spat:
    msg = decode_frame(frame) if frame is not None else None
    assert isinstance(msg, Spat)
    return msg


def map_(frame: bytes | None) -> MapData:
    msg = decode_frame(frame) if frame is not None else None
    assert isinstance(msg, MapData)
    return msg


def group(s: Spat, sg: int) -> Any:
    return next(m for m in s.intersections[0].states if m.signal_group == sg)


def stamp(s: Spat) -> datetime:
    i = s.intersections[0]
    made = moy_dsecond_to_utc(i.moy, i.timestamp_ms, 2026)
    assert made is not None
    return made


def check_spat(
    kind: str, faulted: Callable[[float, Spat, Spat], None], **fault: Any
) -> dict[float, bytes | None]:
    """Run the fault; outside the window the bytes are the clean ones, inside `faulted(t,
    clean, faulty)` holds (and something differs)."""
    spats, maps = run({"kind": kind, **fault})
    for t in TICKS:
        if in_window(t):
            assert spats[t] != CLEAN_SPAT[t], t
            if spats[t] is not None:
                faulted(t, spat(CLEAN_SPAT[t]), spat(spats[t]))
        elif kind != "rsu-restart" or t < START_S:
            assert spats[t] == CLEAN_SPAT[t], t
    return spats


def tm_diff_s(a: int | None, b: int | None) -> float:
    assert a is not None and b is not None
    return ((a - b + 18000) % 36000 - 18000) / 10


def test_end_time_offset_shifts_the_targeted_group_only() -> None:
    def faulted(_t: float, clean: Spat, bad: Spat) -> None:
        for f in ("min_end", "max_end", "likely_time"):
            assert (
                tm_diff_s(
                    getattr(group(bad, 2).events[0], f), getattr(group(clean, 2).events[0], f)
                )
                == -4.0
            )
        assert group(bad, 4) == group(clean, 4)

    check_spat("spat-end-time-offset", faulted, target=2, params={"offset_s": -4.0})


def test_likely_time_jumps_within_its_bound_and_is_seeded() -> None:
    jumps = set()

    def faulted(_t: float, clean: Spat, bad: Spat) -> None:
        d = tm_diff_s(group(bad, 2).events[0].likely_time, group(clean, 2).events[0].likely_time)
        assert abs(d) <= 3.0
        jumps.add(d)
        assert group(bad, 2).events[0].min_end == group(clean, 2).events[0].min_end

    spats = check_spat("spat-likely-time-jump", faulted, params={"jump_s": 3.0, "period_s": 1.0})
    assert len(jumps) == 3  # one draw per second of the 3 s window
    assert run({"kind": "spat-likely-time-jump", "params": {"jump_s": 3.0}})[0] == spats


def test_timing_missing_drops_every_end_time() -> None:
    def faulted(_t: float, clean: Spat, bad: Spat) -> None:
        for ev in group(bad, 2).events:
            assert ev.min_end is None and ev.max_end is None and ev.likely_time is None
        assert [e.phase for e in group(bad, 2).events] == [e.phase for e in group(clean, 2).events]

    check_spat("spat-timing-missing", faulted)


def test_state_wrong_allows_the_movement_during_the_red() -> None:
    def faulted(_t: float, clean: Spat, bad: Spat) -> None:
        assert group(clean, 2).events[0].phase is MovementPhaseState.STOP_AND_REMAIN
        assert group(bad, 2).events[0].phase is MovementPhaseState.PROTECTED_MOVEMENT_ALLOWED
        assert group(bad, 4) == group(clean, 4)  # green: not red, left alone

    check_spat("spat-state-wrong", faulted, params={"state": "protected-Movement-Allowed"})


def test_frozen_repeats_the_first_spat_of_the_window() -> None:
    spats, _ = run({"kind": "spat-frozen"})
    assert {spats[t] for t in TICKS if in_window(t)} == {CLEAN_SPAT[START_S]}
    assert all(spats[t] == CLEAN_SPAT[t] for t in TICKS if not in_window(t))
    assert CLEAN_SPAT[START_S + 0.1] != CLEAN_SPAT[START_S]


def test_stale_timestamp_lags_the_stamp_not_the_content() -> None:
    def faulted(_t: float, clean: Spat, bad: Spat) -> None:
        assert (stamp(clean) - stamp(bad)).total_seconds() == pytest.approx(2.5)
        assert group(bad, 2) == group(clean, 2)

    check_spat("spat-stale-timestamp", faulted, params={"age_s": 2.5})


def test_rsu_clock_offset_moves_every_time_field() -> None:
    def faulted(_t: float, clean: Spat, bad: Spat) -> None:
        assert (stamp(bad) - stamp(clean)).total_seconds() == pytest.approx(-3.0)
        assert tm_diff_s(group(bad, 4).events[0].min_end, group(clean, 4).events[0].min_end) == -3

    check_spat("rsu-clock-offset", faulted, params={"offset_s": -3.0})


def test_group_swap_exchanges_the_states() -> None:
    def faulted(_t: float, clean: Spat, bad: Spat) -> None:
        assert group(bad, 2).events == group(clean, 4).events
        assert group(bad, 4).events == group(clean, 2).events

    check_spat("spat-group-swap", faulted)


def test_intersection_id_wrong() -> None:
    def faulted(_t: float, clean: Spat, bad: Spat) -> None:
        assert clean.intersections[0].id == 7 and bad.intersections[0].id == 8

    check_spat("spat-intersection-id-wrong", faulted)


def test_revision_mismatch_renumbers_the_groups_away_from_the_map() -> None:
    def faulted(_t: float, clean: Spat, bad: Spat) -> None:
        assert {m.signal_group for m in bad.intersections[0].states} == {12, 14, 16}

    check_spat("spat-revision-mismatch", faulted)
    map_groups = {
        c.signal_group for ln in map_(CLEAN_MAP[0.0]).intersections[0].lanes for c in ln.connections
    }
    assert map_groups == {2}


def test_timemark_rollover_saturates_end_times_past_the_top_of_the_hour() -> None:
    def faulted(_t: float, clean: Spat, bad: Spat) -> None:
        # group 2's red ends 10 s past the hour: TimeMark 100 on the clean SPaT
        assert group(clean, 2).events[0].min_end == 100
        assert group(bad, 2).events[0].min_end == 35999
        assert group(bad, 4).events[0].min_end == 35999  # 25 s: past the top too

    check_spat("timemark-rollover", faulted)


def test_outage_sends_nothing_and_restart_resets_the_revision() -> None:
    spats, maps = run({"kind": "rsu-outage"})
    assert [t for t in TICKS if spats[t] is None] == [t for t in TICKS if in_window(t)]
    assert [t for t in MAP_TICKS if maps[t] is None] == [3.0, 4.0, 5.0]
    spats = check_spat("rsu-restart", lambda _t, _c, _b: None)
    after = [spat(spats[t]).intersections[0].revision for t in TICKS if t >= END_S]
    assert after[:3] == [0, 1, 2]
    assert spat(CLEAN_SPAT[END_S]).intersections[0].revision != 0


def test_map_missing() -> None:
    _, maps = run({"kind": "map-missing"})
    assert {t: f for t, f in maps.items() if f is not None} == {
        t: f for t, f in CLEAN_MAP.items() if not in_window(t)
    }


def revisions(m: MapData) -> tuple[int, int]:
    return m.msg_issue_revision, m.intersections[0].revision


def test_map_lane_offset_moves_the_geometry_with_a_new_revision_then_corrects_it() -> None:
    _, maps = run({"kind": "map-lane-offset", "params": {"north_m": 4.0}})
    clean = map_(CLEAN_MAP[0.0])
    for t in MAP_TICKS:
        m = map_(maps[t])
        if t < START_S:
            assert maps[t] == CLEAN_MAP[t]
        elif in_window(t):
            c, i = clean.intersections[0], m.intersections[0]
            x, y = LocalFrame(c.ref_lat_deg, c.ref_lon_deg).to_xy(i.ref_lat_deg, i.ref_lon_deg)
            assert (x, y) == (pytest.approx(0.0, abs=0.02), pytest.approx(4.0, abs=0.02))
            assert revisions(m) == (1, 1) and i.lanes == c.lanes
        else:
            assert (
                revisions(m) == (2, 2)
                and m.intersections[0].ref_lat_deg == clean.intersections[0].ref_lat_deg
            )


def test_map_wrong_connection_links_the_lanes_to_another_group() -> None:
    _, maps = run({"kind": "map-wrong-connection", "target": 2, "params": {"signal_group": 4}})
    for t in MAP_TICKS:
        groups = {
            c.signal_group for ln in map_(maps[t]).intersections[0].lanes for c in ln.connections
        }
        assert groups == ({4} if in_window(t) else {2})


def test_a_fault_that_would_name_the_true_id_is_refused() -> None:
    with pytest.raises(ValueError, match="true id"):
        run({"kind": "spat-intersection-id-wrong", "params": {"id": 7}})


# --- SPaT and MAP as deployments send them ----------------------------------------------


def test_end_unknown_sends_the_reds_end_as_the_spats_own_time_stamp() -> None:
    def faulted(_t: float, clean: Spat, bad: Spat) -> None:
        red = group(bad, 2).events[0]
        assert group(clean, 2).events[0].phase is MovementPhaseState.STOP_AND_REMAIN
        assert red.phase is MovementPhaseState.STOP_AND_REMAIN
        assert red.min_end == time_mark(stamp(bad)) and time_mark(stamp(bad)) != 0
        assert red.max_end is None and red.likely_time is None
        assert group(bad, 2).events[1:] == group(clean, 2).events[1:]
        assert group(bad, 4) == group(clean, 4) and group(bad, 6) == group(clean, 6)

    check_spat("spat-end-unknown", faulted)


def test_end_unknown_before_the_stamp_and_in_every_phase() -> None:
    def faulted(_t: float, clean: Spat, bad: Spat) -> None:
        for sg in (2, 4, 6):
            now = group(bad, sg).events[0]
            assert tm_diff_s(now.min_end, time_mark(stamp(bad))) == -0.3
            assert now.max_end is None and now.likely_time is None
            assert now.phase is group(clean, sg).events[0].phase

    check_spat("spat-end-unknown", faulted, params={"before_s": 0.3, "during": "always"})


def test_min_above_max_puts_the_max_end_before_the_min_end() -> None:
    def faulted(_t: float, clean: Spat, bad: Spat) -> None:
        now, was = group(bad, 2).events[0], group(clean, 2).events[0]
        assert tm_diff_s(now.max_end, now.min_end) == -2.5
        assert (now.min_end, now.likely_time) == (was.min_end, was.likely_time)
        assert group(bad, 2).events[1:] == group(clean, 2).events[1:]
        assert group(bad, 4) == group(clean, 4)

    check_spat("spat-min-above-max", faulted, target=2, params={"by_s": 2.5})


@pytest.mark.parametrize(
    ("direction", "offsets_s"),
    [("alternate", [3.0, 0.0, 3.0]), ("later", [3.0, 6.0, 9.0]), ("earlier", [-3.0, -6.0, -9.0])],
)
def test_end_jump_moves_the_current_end_every_n_spats(
    direction: str, offsets_s: list[float]
) -> None:
    spats, _ = run(
        {
            "kind": "spat-end-jump",
            "target": 4,
            "params": {"jump_s": 3.0, "every_spats": 10, "direction": direction},
        }
    )
    seen = []
    for t in TICKS:
        if not in_window(t):
            assert spats[t] == CLEAN_SPAT[t], t
            continue
        bad, clean = spat(spats[t]), spat(CLEAN_SPAT[t])
        now, was = group(bad, 4).events[0], group(clean, 4).events[0]
        (d,) = {
            tm_diff_s(getattr(now, f), getattr(was, f))
            for f in ("min_end", "max_end", "likely_time")
        }
        seen.append(d)
        assert group(bad, 4).events[1:] == group(clean, 4).events[1:]
        assert group(bad, 2) == group(clean, 2)
    # the window's 30 SPaTs (10 Hz), one jump at its first and every 10th after
    assert seen == [o for o in offsets_s for _ in range(10)]


def test_conflicting_green_shows_the_crossing_group_green_with_the_other() -> None:
    def faulted(_t: float, clean: Spat, bad: Spat) -> None:
        # group 4 is green: group 2 (red) is sent protected-green as well, its timing kept
        assert group(clean, 2).events[0].phase is MovementPhaseState.STOP_AND_REMAIN
        assert group(bad, 2).events[0] == dataclasses.replace(
            group(clean, 2).events[0], phase=MovementPhaseState.PROTECTED_MOVEMENT_ALLOWED
        )
        assert group(bad, 2).events[1:] == group(clean, 2).events[1:]
        assert group(bad, 4) == group(clean, 4) and group(bad, 6) == group(clean, 6)

    check_spat("spat-conflicting-green", faulted)


def test_conflicting_green_permissive_on_another_pair() -> None:
    def faulted(_t: float, clean: Spat, bad: Spat) -> None:
        assert group(bad, 6).events[0].phase is MovementPhaseState.PERMISSIVE_MOVEMENT_ALLOWED
        assert group(clean, 6).events[0].phase is MovementPhaseState.PROTECTED_CLEARANCE
        assert group(bad, 2) == group(clean, 2)

    check_spat(
        "spat-conflicting-green",
        faulted,
        params={"groups": [6, 4], "state": "permissive-Movement-Allowed"},
    )


def test_skip_yellow_drops_the_clearance_and_shows_the_red_during_it() -> None:
    def faulted(_t: float, clean: Spat, bad: Spat) -> None:
        # group 6 in its yellow: the red after it (its end unchanged) is the current event
        assert [e.phase for e in group(clean, 6).events][
            0
        ] is MovementPhaseState.PROTECTED_CLEARANCE
        assert group(bad, 6).events == group(clean, 6).events[1:]
        assert group(bad, 6).events[0].phase is MovementPhaseState.STOP_AND_REMAIN
        # group 4 green: its next event is the red
        g, _y, r = group(clean, 4).events
        assert group(bad, 4).events == [g, r]
        assert group(bad, 2) == group(clean, 2)  # no clearance in its list

    check_spat("spat-skip-yellow", faulted)


def test_map_signal_group_zero_on_the_targets_connections_with_a_new_revision() -> None:
    # the one lane's connections are group 2's: only a fault on 2 changes them
    for target, in_window_groups in ((2, {0}), (None, {2}), (4, {2})):
        _, maps = run({"kind": "map-signal-group-zero", "target": target})
        for t in MAP_TICKS:
            m = map_(maps[t])
            groups = {c.signal_group for ln in m.intersections[0].lanes for c in ln.connections}
            if t < START_S:
                assert maps[t] == CLEAN_MAP[t]
            elif in_window(t):
                assert groups == in_window_groups and revisions(m) == (1, 1)
            else:
                assert groups == {2} and revisions(m) == (2, 2)


@pytest.mark.parametrize(
    ("fault", "message"),
    [
        ({"kind": "spat-end-unknown", "params": {"before_s": -0.1}}, "before_s"),
        ({"kind": "spat-end-unknown", "params": {"during": "green"}}, "during"),
        ({"kind": "spat-min-above-max", "params": {"by_s": 0}}, "by_s"),
        ({"kind": "spat-min-above-max", "params": {"by_s": 1800}}, "by_s"),
        ({"kind": "spat-end-jump", "params": {"jump_s": 0}}, "jump_s"),
        ({"kind": "spat-end-jump", "params": {"every_spats": 0}}, "every_spats"),
        ({"kind": "spat-end-jump", "params": {"direction": "up"}}, "direction"),
        ({"kind": "spat-conflicting-green", "params": {"groups": [2, 2]}}, "two different"),
        ({"kind": "spat-conflicting-green", "params": {"groups": [0, 4]}}, "groups.0"),
        (
            {"kind": "spat-conflicting-green", "params": {"state": "stop-And-Remain"}},
            "'stop-And-Remain' is not a permitted movement",
        ),
        ({"kind": "spat-conflicting-green", "target": 2}, "takes no target"),
        ({"kind": "spat-skip-yellow", "params": {"groups": [2]}}, "params.groups: unknown key"),
        ({"kind": "map-signal-group-zero", "target": 256}, "not in 0..255"),
    ],
)
def test_bad_parameters_of_the_deployment_kinds_name_the_field(
    fault: dict[str, Any], message: str
) -> None:
    with pytest.raises(FaultError, match=f"fault '{fault['kind']}'.*{message}"):
        KINDS.check(FaultSpec(**fault))


def test_signal_group_zero_refuses_group_zero_as_its_target() -> None:
    with pytest.raises(ValueError, match="signal group 0 already"):
        run({"kind": "map-signal-group-zero", "target": 0})
