"""`[[flows]]`: validation at load, seeded departures and connected set, the realised share,
and a flow's vehicles in libsumo with the truth's connected flags."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from hil.scenarios.flows import FlowSpec, flow_vehicles
from hil.scenarios.loader import BUILTIN_DIR, ScenarioError, load_scenario
from hil.scenarios.model import Scenario
from hil.sim.sumo import SumoWorld

BASE = (BUILTIN_DIR / "single-red.toml").read_text()
FLOW = """
[[flows]]
leg = "south"
lanes = [0, 1]
vehicles_per_hour = 600.0
connected_share = 0.5
"""


def _load(tmp_path: Path, flows: str) -> Scenario:
    path = tmp_path / "flows.toml"
    path.write_text(BASE + flows)
    return load_scenario(path)


def test_a_flow_loads_with_its_defaults(tmp_path: Path) -> None:
    sc = _load(tmp_path, FLOW)
    (flow,) = sc.flows
    assert (flow.leg, flow.lanes, flow.begin_s, flow.end_s) == ("south", (0, 1), 0.0, None)
    assert flow.krauss.sigma == 0.0 and flow.connected_share == 0.5


@pytest.mark.parametrize(
    ("old", "new", "error"),
    [
        ("= 0.5", "= 1.5", r"flows\.0\.connected_share: Input should be less than or equal to 1"),
        ("= 600.0", "= 0.0", r"flows\.0\.vehicles_per_hour: Input should be greater than 0"),
        ("= 600.0", "= nan", r"flows\.0\.vehicles_per_hour: Input should be a finite number"),
        ("[0, 1]", "[0, 0]", r"flows\.0\.lanes: lanes must be distinct, got \[0, 0\]"),
        ("[0, 1]", "[2]", r"flows\.0\.lanes\.0: Input should be 0 or 1"),
        ('"south"', '"up"', r"flows\.0\.leg: Input should be 'south', 'east', 'north' or 'west'"),
        ("= 0.5", "= 0.5\nshare = 0.5", r"flows\.0\.share: unknown key"),
        ("= 0.5", "= 0.5\nkrauss = { sigma = 1.5 }", r"flows\.0\.krauss\.sigma: Input should be"),
        ("= 0.5", "= 0.5\nbegin_s = 9.0\nend_s = 5.0", r"end_s 5\.0 must be after begin_s 9\.0"),
        ("= 0.5", "= 0.5\nbegin_s = 80.0", r"flow 'flow1': begin_s 80\.0 is not before duration_s"),
    ],
)
def test_a_bad_flow_is_named_at_load(tmp_path: Path, old: str, new: str, error: str) -> None:
    with pytest.raises(ScenarioError, match=error):
        _load(tmp_path, FLOW.replace(old, new))


def test_flow_ids_collide_with_each_other_or_a_listed_vehicle(tmp_path: Path) -> None:
    with pytest.raises(ScenarioError, match=r"flow ids collide: \['a'\]"):
        _load(tmp_path, (FLOW + 'id = "a"\n') * 2)
    listed = '\n[[vehicles]]\nid = "a.0.1"\nrole = "other"\ndistance_to_stop_bar_m = 300.0\n'
    listed += "speed_mps = 10.0\n"
    with pytest.raises(ScenarioError, match=r"vehicle ids \['a\.0\.1'\] collide .* flow 'a'"):
        _load(tmp_path, FLOW + 'id = "a"\n' + listed)


def _flow(**changes: object) -> FlowSpec:
    return FlowSpec.model_validate({"vehicles_per_hour": 900.0, "lanes": [0, 1]} | changes)


def test_same_seed_same_vehicles_other_seed_other_vehicles() -> None:
    flows = [_flow(connected_share=0.5), _flow(leg="east", connected_share=0.3)]
    first = flow_vehicles(flows, 11, 600.0)
    assert first == flow_vehicles(flows, 11, 600.0)
    other = flow_vehicles(flows, 12, 600.0)
    assert [v.depart_s for v in other] != [v.depart_s for v in first]
    connected = {v.id for v in first if v.connected}
    assert connected and connected != {v.id for v in other if v.connected}
    assert len({v.id for v in first}) == len(first)
    # each (flow, lane) has a stream of its own: its draws do not depend on another flow's
    assert [v for v in first if v.flow_id == "flow1"] == flow_vehicles(flows[:1], 11, 600.0)


def test_the_share_changes_who_is_connected_and_nothing_else() -> None:
    by_share = {s: flow_vehicles([_flow(connected_share=s)], 5, 1800.0) for s in (0, 0.3, 0.7, 1)}
    departures = {s: [(v.id, v.depart_s) for v in vs] for s, vs in by_share.items()}
    assert len({tuple(d) for d in departures.values()}) == 1
    sets = {s: {v.id for v in vs if v.connected} for s, vs in by_share.items()}
    assert sets[0] == set() and sets[1] == {v.id for v in by_share[1]}
    assert sets[0] < sets[0.3] < sets[0.7] < sets[1]


def test_departures_keep_to_the_window_in_order() -> None:
    vehicles = flow_vehicles([_flow(begin_s=100.0, end_s=400.0)], 2, 300.0)
    assert vehicles and all(100.0 < v.depart_s <= 300.0 for v in vehicles)
    for lane in (0, 1):
        times = [v.depart_s for v in vehicles if v.lane == lane]
        assert times == sorted(times)


@pytest.mark.parametrize("share", [0.1, 0.5, 0.9])
def test_the_realised_share_and_rate_are_those_asked(share: float) -> None:
    """Over n vehicles the connected count is Binomial(n, share): within 4 standard deviations
    (a miss by chance has probability 6e-5). The count over the hour is Poisson(rate * T):
    within 4 of its standard deviations too."""
    hours, rate = 2.0, 1200.0
    vehicles = flow_vehicles(
        [_flow(vehicles_per_hour=rate, connected_share=share)], 9, hours * 3600
    )
    expected_n = rate * hours * 2  # two lanes
    assert abs(len(vehicles) - expected_n) <= 4 * math.sqrt(expected_n)
    n = len(vehicles)
    connected = sum(v.connected for v in vehicles)
    assert abs(connected - share * n) <= 4 * math.sqrt(n * share * (1 - share))


def test_a_flow_drives_in_sumo_with_its_connected_flags(tmp_path: Path) -> None:
    """The route file holds the flow's vehicles (the same for the same seed); each one that
    enters is in the truth with its drawn `connected` flag and role `flow`, keeps its lane and
    drives through; the listed vehicles and the ego are untouched."""
    sc = _load(tmp_path, FLOW.replace("600.0", "1200.0"))
    sc = Scenario.model_validate({**sc.model_dump(), "duration_s": 40.0})
    drawn = {v.id: v for v in flow_vehicles(sc.flows, sc.seed, sc.duration_s)}
    seen: dict[str, tuple[bool, str, set[str]]] = {}
    with SumoWorld(sc, tmp_path / "a") as world:
        while world.time_s < sc.duration_s - 1e-9:
            truth = world.step()
            world.apply_ego_accel(None)
            for v in truth.vehicles:
                if v.id in drawn:
                    lanes = seen.get(v.id, (v.connected, v.role, set()))[2]
                    lanes.add(v.lane_id)
                    seen[v.id] = (v.connected, v.role, lanes)
            assert truth.ego is None or truth.ego.connected
    route = (tmp_path / "a" / "scenario.rou.xml").read_text()
    assert all(f'id="{vid}"' in route for vid in drawn)
    assert len(seen) >= 0.8 * sum(v.depart_s < sc.duration_s - 1 for v in drawn.values())
    assert {vid: flag for vid, (flag, _, _) in seen.items()} == {
        vid: drawn[vid].connected for vid in seen
    }
    assert {role for _, role, _ in seen.values()} == {"flow"}
    for vid, (_, _, lanes) in seen.items():  # its ingress lane, then only non-ingress lanes
        ingress = {lane for lane in lanes if lane.startswith("S2C")}
        assert ingress == {f"S2C_{drawn[vid].lane}"}, (vid, lanes)
    with SumoWorld(sc, tmp_path / "b", start=False) as again:
        again.close()
    assert (tmp_path / "b" / "scenario.rou.xml").read_text() == route


def test_flow_red_draws_what_its_description_says() -> None:
    """Six vehicles on the ego's lane, four of them connected, at seed 6; all left 17 s or more
    before the ego enters, so none is near its start (SUMO can insert it)."""
    sc = load_scenario("flow-red")
    ahead = [v for v in flow_vehicles(sc.flows, sc.seed, sc.duration_s) if v.flow_id == "ahead"]
    assert (len(ahead), sum(v.connected for v in ahead)) == (6, 4)
    assert {(v.leg, v.lane) for v in ahead} == {("south", sc.ego.lane)}
    assert max(v.depart_s for v in ahead) <= sc.ego.depart_s - 17.0


def _flow_truths(sc: Scenario, out: Path) -> list[tuple[tuple[str, bool, float, float], ...]]:
    rows = []
    with SumoWorld(sc, out) as world:
        while world.time_s < sc.duration_s - 1e-9:
            truth = world.step()
            world.apply_ego_accel(None)
            rows.append(
                tuple((v.id, v.connected, v.lane_pos_m, v.speed_mps) for v in truth.vehicles)
            )
    return rows


def test_same_seed_same_traffic_other_seed_other_traffic(tmp_path: Path) -> None:
    """Every vehicle of every step, flows with Krauss sigma included: a function of the seed."""
    sc = _load(
        tmp_path, FLOW.replace("lanes = [0, 1]", "lanes = [1]") + "krauss = { sigma = 0.5 }\n"
    )
    sc = Scenario.model_validate({**sc.model_dump(), "duration_s": 30.0})
    first = _flow_truths(sc, tmp_path / "a")
    assert first == _flow_truths(sc, tmp_path / "b")
    other = Scenario.model_validate({**sc.model_dump(), "seed": sc.seed + 1})
    assert _flow_truths(other, tmp_path / "c") != first
