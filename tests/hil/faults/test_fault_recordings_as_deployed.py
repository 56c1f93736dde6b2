"""The SPaT and MAP kinds for what imported field streams carry, through the real
processes: one lockstep run of `examples/faults/spat-as-deployed.toml` (six faults in turn,
windows apart), each shown from what rsu-sim put on the air (`/rsu-sim/v2x/air`, decoded as a
receiver reads it) in its window and only there."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest
from support.lockstep_runs import run_ok
from support.recordings import air_spats, messages, within

from hil.scenarios import load_scenario

pytestmark = pytest.mark.hil
EXAMPLE = Path(__file__).parents[3] / "examples" / "faults" / "spat-as-deployed.toml"
SCENARIO = load_scenario(EXAMPLE)
WINDOWS = {f.kind: (f.start_s, f.end_s) for f in SCENARIO.fault_specs()}
RED_END_TM = 18550  # group 2's red ends at 14:30:55: TimeMark 30 min 55 s in tenths
GROUP_4_RED_END_TM = 18920  # group 4 red from 53 s through 2's green, yellow, all-red: 92 s
GROUPS = {2, 4, 6, 8}

Spats = list[tuple[float, dict[str, Any]]]


@pytest.fixture(scope="module")
def air(tmp_path_factory: pytest.TempPathFactory) -> list[dict[str, Any]]:
    out = tmp_path_factory.mktemp("as-deployed")
    run_ok(SCENARIO, out)
    return list(messages(out, "/rsu-sim/v2x/air"))


@pytest.fixture(scope="module")
def spats(air: list[dict[str, Any]]) -> Spats:
    return air_spats(air)


def _in(kind: str, t_s: float) -> bool:
    return within(t_s, *WINDOWS[kind])


def _events(spat: dict[str, Any], group: int) -> list[dict[str, Any]]:
    (inter,) = spat["intersections"]
    return next(m["state-time-speed"] for m in inter["states"] if m["signalGroup"] == group)


def _stamp_tm(spat: dict[str, Any]) -> int:
    """The SPaT's own time stamp as a TimeMark: its minute in the hour, its tenth in the minute."""
    (inter,) = spat["intersections"]
    return (inter["moy"] % 60) * 600 + round(inter["timeStamp"] / 100)


def test_end_unknown_sends_the_red_as_ending_at_its_own_stamp_in_its_window_only(
    spats: Spats,
) -> None:
    seen = 0
    for t, s in spats:
        if t >= WINDOWS["spat-min-above-max"][0]:
            break
        timing = _events(s, 2)[0]["timing"]
        if _in("spat-end-unknown", t):
            assert timing == {"minEndTime": _stamp_tm(s)}, t
            seen += 1
        else:
            assert timing == dict.fromkeys(("minEndTime", "maxEndTime", "likelyTime"), RED_END_TM)
    assert seen == 20


def test_min_above_max_in_its_window_only(spats: Spats) -> None:
    for t, s in spats:
        if not within(t, 7.0, 11.0):
            continue
        timing = _events(s, 2)[0]["timing"]
        later = -50 if _in("spat-min-above-max", t) else 0
        assert (timing["minEndTime"], timing["maxEndTime"]) == (RED_END_TM, RED_END_TM + later), t


def test_end_jump_moves_the_reds_end_5_s_once_a_second_in_its_window_only(spats: Spats) -> None:
    moved = []
    for t, s in spats:
        if not within(t, 11.0, 16.0):
            continue
        timing = _events(s, 2)[0]["timing"]
        (end,) = {timing[f] for f in ("minEndTime", "maxEndTime", "likelyTime")}
        if _in("spat-end-jump", t):
            moved.append(end - RED_END_TM)
        else:
            assert end == RED_END_TM, t
    assert moved == [50] * 10 + [0] * 10 + [50] * 10


def test_conflicting_green_shows_group_2_green_with_group_4_in_its_window_only(
    spats: Spats,
) -> None:
    for t, s in spats:
        if not within(t, 16.0, 20.0):
            continue
        two, four = _events(s, 2)[0], _events(s, 4)[0]
        assert four["eventState"] == "protected-Movement-Allowed", t
        shown = (
            "protected-Movement-Allowed" if _in("spat-conflicting-green", t) else "stop-And-Remain"
        )
        assert two["eventState"] == shown, t
        assert two["timing"]["minEndTime"] == RED_END_TM, t


def test_signal_group_zero_on_group_4s_lanes_in_its_window_only(air: list[dict[str, Any]]) -> None:
    maps = [
        (m["created_s"], m["message"]["value"]["MapData"])
        for m in air
        if "MapData" in m["message"]["value"]
    ]
    seen = 0
    for t, m in maps:
        (inter,) = m["intersections"]
        groups = {c["signalGroup"] for lane in inter["laneSet"] for c in lane.get("connectsTo", [])}
        zero = _in("map-signal-group-zero", t)
        assert groups == ({0} | GROUPS - {4} if zero else GROUPS), t
        seen += zero
    assert seen == 3


def test_skip_yellow_shows_group_4s_red_during_its_yellow_in_its_window_only(
    spats: Spats,
) -> None:
    current, clearances = [], []
    for t, s in spats:
        if not within(t, 46.0, 53.0):
            continue
        events = _events(s, 4)
        states = [e["eventState"] for e in events]
        if not _in("spat-skip-yellow", t):
            if t >= 48.5:
                clearances.append(states[0])
            continue
        assert "protected-clearance" not in states, t
        if states[0] == "protected-Movement-Allowed":  # the green: the red is its next event
            assert states[1] == "stop-And-Remain", t
        else:  # in the yellow: the red after it, with its end
            assert states[0] == "stop-And-Remain", t
            assert events[0]["timing"]["minEndTime"] == GROUP_4_RED_END_TM, t
        current.append((t, states[0]))
    # green until the yellow's onset at 48 s (the SPaT a step behind the controller), then red
    switch = next(t for t, state in current if state == "stop-And-Remain")
    assert 48.0 <= switch <= 48.3
    assert all((state == "stop-And-Remain") == (t >= switch) for t, state in current)
    assert clearances and set(clearances) == {"protected-clearance"}  # 51-53 s: the yellow
