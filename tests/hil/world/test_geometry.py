"""Lane geometry for the MAP: stop bar first, signal groups and link indices from the net."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest
import sumolib

from hil.world import EGO_LEG, LEGS, TLS_ID, build_network, load_geometry
from hil.world.geometry import moved_geometry
from rlrws.j2735.geometry import LocalFrame
from rlrws.messages.geometry import WorldGeometry, load_geometry_file


@pytest.fixture(scope="module")
def geometry(tmp_path_factory: pytest.TempPathFactory) -> WorldGeometry:
    return load_geometry(build_network(tmp_path_factory.mktemp("world")))


def _dist_m(a: tuple[float, float], b: tuple[float, float]) -> float:
    dn = math.radians(b[0] - a[0]) * 6_371_000.0
    de = math.radians(b[1] - a[1]) * 6_371_000.0 * math.cos(math.radians(a[0]))
    return math.hypot(dn, de)


def test_every_leg_has_two_ingress_and_two_egress_lanes(geometry: WorldGeometry) -> None:
    assert len(geometry.ingress) == 8 and len(geometry.egress) == 8
    ids = [lane.map_lane_id for lane in (*geometry.ingress, *geometry.egress)]
    assert len(set(ids)) == len(ids) and all(1 <= i <= 255 for i in ids)


def test_ego_lane_starts_at_the_stop_bar_and_runs_south(geometry: WorldGeometry) -> None:
    lane = geometry.ingress_lane(f"{EGO_LEG.ingress_edge}_0")
    assert lane.signal_group == 2
    bar, upstream = lane.nodes_latlon[0], lane.nodes_latlon[-1]
    centre = (geometry.ref_lat_deg, geometry.ref_lon_deg)
    assert _dist_m(bar, centre) < 15.0  # the bar is at the junction's edge
    assert upstream[0] < bar[0]  # upstream is south of the bar for a northbound approach
    assert _dist_m(bar, upstream) == pytest.approx(lane.length_m, abs=1.0)
    nodes = lane.nodes_latlon
    steps = [_dist_m(a, b) for a, b in zip(nodes, nodes[1:], strict=False)]
    assert max(steps) <= 100.5


def test_links_match_the_built_network(geometry: WorldGeometry) -> None:
    net = sumolib.net.readNet(geometry.net_file)
    expected = {(i.getID(), o.getID(), k) for i, o, k in net.getTLS(TLS_ID).getConnections()}
    got = {
        (lane.lane_id, link.egress_lane_id, link.link_index)
        for lane in geometry.ingress
        for link in lane.links
    }
    assert got == expected
    egress_ids = {lane.map_lane_id for lane in geometry.egress}
    for lane in geometry.ingress:
        leg = LEGS[lane.leg]
        assert lane.signal_group == leg.signal_group
        assert all(eg in egress_ids and sg == leg.signal_group for eg, sg in lane.connects_to)
        assert "s" in {link.direction for link in lane.links}


def test_geometry_is_json_ready(geometry: WorldGeometry) -> None:
    data = json.loads(json.dumps(geometry.to_json_dict()))
    assert data["ingress"][0]["nodes_latlon"][0] == list(geometry.ingress[0].nodes_latlon[0])


def test_the_written_file_reads_back_as_the_same_geometry(
    geometry: WorldGeometry, tmp_path: Path
) -> None:
    path = tmp_path / "geometry.json"
    path.write_text(json.dumps(geometry.to_json_dict(), indent=1))
    assert load_geometry_file(path) == geometry


def test_unknown_lane_names_the_known_ones(geometry: WorldGeometry) -> None:
    with pytest.raises(KeyError, match="S2C_0"):
        geometry.ingress_lane("X_0")


def test_a_moved_junction_is_the_same_lanes_elsewhere_as_another_intersection(
    geometry: WorldGeometry,
) -> None:
    moved = moved_geometry(geometry, 1000.0, -250.0, intersection_id=1822, tls_id="rsu-east")
    assert (moved.intersection_id, moved.tls_id) == (1822, "rsu-east")
    frame = LocalFrame(geometry.ref_lat_deg, geometry.ref_lon_deg)
    assert frame.to_xy(moved.ref_lat_deg, moved.ref_lon_deg) == pytest.approx((1000.0, -250.0))
    lanes = zip((*geometry.ingress, *geometry.egress), (*moved.ingress, *moved.egress), strict=True)
    for old, new in lanes:
        assert new.model_copy(update={"nodes_latlon": old.nodes_latlon}) == old
        for a, b in zip(old.nodes_latlon, new.nodes_latlon, strict=True):
            x0, y0 = frame.to_xy(*a)
            x1, y1 = frame.to_xy(*b)
            assert (x1 - x0, y1 - y0) == pytest.approx((1000.0, -250.0), abs=0.01)
