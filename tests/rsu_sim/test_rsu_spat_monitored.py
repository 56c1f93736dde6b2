"""The rig's nominal SPaT passes the warner's conflict monitor: the built-in world's MAP
gives the crossings a four-leg junction has, and no built-in signal plan, sent by rsu-sim's
SpatBuilder over more than a whole cycle, permits two of them at once, moves an end, skips a
yellow or contradicts itself, also through the rig's link faults that duplicate, delay and
reorder it."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from datetime import datetime, timedelta

import pytest

from hil.scenarios.loader import BUILTIN_SCENARIOS, load_scenario
from hil.scenarios.signal import SignalPlan, plan_truth
from hil.world import EGO_LEG, INTERSECTION_ID, TLS_ID, build_network, load_geometry
from rlrws.app.intersections import IntersectionSettings, IntersectionStore
from rlrws.app.monitor import ConflictMonitor
from rlrws.bus.link import LinkEmulator, LinkSettings
from rlrws.j2735 import IntersectionRef, MapData, MovementPhaseState
from rlrws.j2735.conflicts import conflict, crossings
from rlrws.messages.faults import FaultSpec
from rsu_sim.mapdata import build_map
from rsu_sim.spat import SpatBuilder

SEND_PERIOD_S = 0.1  # rsu-sim's SPaT rate


@pytest.fixture(scope="module")
def world_map(tmp_path_factory: pytest.TempPathFactory) -> MapData:
    return build_map(load_geometry(build_network(tmp_path_factory.mktemp("world"))))


def test_the_worlds_crossing_groups_are_those_of_crossing_roads(world_map: MapData) -> None:
    """Groups 2/6 (the main road's two approaches) and 4/8 (the cross road's) run together:
    their movements cross only where a left turn sharing its through's group (a green ball,
    SUMO's permissive left) meets the oncoming traffic it yields to. Every group of one road
    crosses every group of the other."""
    found = crossings(world_map.intersections[0])
    protected = dict.fromkeys((2, 4, 6, 8), MovementPhaseState.PROTECTED_MOVEMENT_ALLOWED)
    in_conflict = {frozenset(c.groups) for c in found if c.in_conflict(protected[2], protected[4])}
    assert in_conflict == {frozenset(p) for p in ((2, 4), (2, 8), (4, 6), (6, 8))}
    assert {frozenset(c.groups) for c in found} >= {frozenset((2, 6)), frozenset((4, 8))}
    assert conflict(found, {2: protected[2], 6: protected[6]}) is None


def _clock(name: str) -> Callable[[float], datetime]:
    t0 = load_scenario(name).utc_t0
    return lambda t_s: t0 + timedelta(seconds=t_s)


def _monitored(world_map: MapData) -> tuple[IntersectionStore, ConflictMonitor]:
    store = IntersectionStore(IntersectionSettings(), map_max_age_s=10.0)
    store.on_map(world_map, b"map", 0.0)
    return store, ConflictMonitor()


def _plans() -> list[tuple[str, SignalPlan]]:
    out = []
    for name in BUILTIN_SCENARIOS:
        sc = load_scenario(name)
        out.append((name, sc.signal))
        out += [(f"{name}/{rsu.name}", rsu.signal) for rsu in sc.rsus]
    return out


LINKS = {
    "nominal": LinkSettings(),
    "duplicated-reordered-jittered": LinkSettings(
        distribution="uniform",
        jitter_s=0.1,
        duplicate_p=0.3,
        reorder_p=0.5,
        reorder_delay_s=0.25,
    ),
    "link-faults": LinkSettings(
        faults=(
            FaultSpec(kind="link-jitter", params={"distribution": "exponential"}, seed=1),
            FaultSpec(kind="link-duplicate", params={"delay_s": 0.05}, seed=2),
            FaultSpec(kind="link-reorder", seed=3),
        )
    ),
}
"""The rig's air link as a run has it, then with the faults that change the order in which
SPaTs arrive: a stream taken for a second sender here would degrade every such run."""


@pytest.mark.parametrize("link", LINKS, ids=list(LINKS))
@pytest.mark.parametrize(("name", "plan"), _plans(), ids=[n for n, _ in _plans()])
def test_a_built_in_plan_as_rsu_sim_sends_it_is_consistent(
    name: str, plan: SignalPlan, link: str, world_map: MapData
) -> None:
    utc_at = _clock(name.partition("/")[0])
    store, monitor = _monitored(world_map)
    builder = SpatBuilder(INTERSECTION_ID, utc_at)
    ref = IntersectionRef(None, INTERSECTION_ID)
    emulator = LinkEmulator(LINKS[link], stream=name)
    arrivals = []
    for k in range(round((plan.cycle_s + 10.0) / SEND_PERIOD_S)):
        t_s = k * SEND_PERIOD_S
        truth = plan_truth(plan, t_s, utc_at(t_s).isoformat(), TLS_ID, EGO_LEG.signal_group)
        spat = builder.build(truth, t_s)
        arrivals += [(at_s, k, spat) for _, at_s in emulator.apply(b"spat", t_s)]
    arrivals.sort(key=lambda a: a[0])
    sent = [k for _, k, _ in arrivals]
    assert (sent == sorted(sent)) is (link == "nominal")  # the faults reorder, as said
    for at_s, _, spat in arrivals:
        store.on_spat(spat, at_s)  # as the shell takes it
        monitor.on_spat(spat, at_s, store, utc_at(at_s))
        assert store.spat(ref) is not None
        assert monitor.reason(ref) is None, (at_s, monitor.reason(ref))


def test_the_checks_see_what_the_nominal_run_does_not(world_map: MapData) -> None:
    """The same SPaT with the cross road's group made protected too is caught: the nominal
    result above is not a monitor that checks nothing."""
    utc_at = _clock("single-green-go")
    store, monitor = _monitored(world_map)
    plan = load_scenario("single-green-go").signal
    truth = plan_truth(plan, 1.0, utc_at(1.0).isoformat(), TLS_ID, EGO_LEG.signal_group)
    spat = SpatBuilder(INTERSECTION_ID, utc_at).build(truth, 1.0)
    inter = spat.intersections[0]
    green = next(s for s in inter.states if s.signal_group == 2).events[0]
    assert green.phase is MovementPhaseState.PROTECTED_MOVEMENT_ALLOWED
    states = [
        dataclasses.replace(s, events=[green]) if s.signal_group == 4 else s for s in inter.states
    ]
    faulty = dataclasses.replace(spat, intersections=[dataclasses.replace(inter, states=states)])
    store.on_spat(faulty, 1.0)
    monitor.on_spat(faulty, 1.0, store, utc_at(1.0))
    why = monitor.reason(IntersectionRef(None, INTERSECTION_ID))
    assert why is not None and "signal groups 2 and 4" in why
