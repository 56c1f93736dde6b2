"""The network builds from the plain files, is cached, deterministic and geo-referenced."""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import pytest
import sumolib

from hil.world import LEGS, REF_LAT_DEG, REF_LON_DEG, TLS_ID, build_network


@pytest.fixture(scope="module")
def net_file(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return build_network(tmp_path_factory.mktemp("world"))


def _metres(lat1: float, lon1: float, lat2: float, lon2: float) -> float:
    dn = math.radians(lat2 - lat1) * 6_371_000.0
    de = math.radians(lon2 - lon1) * 6_371_000.0 * math.cos(math.radians(lat1))
    return math.hypot(dn, de)


def test_junction_centre_is_the_reference_point(net_file: Path) -> None:
    net = sumolib.net.readNet(str(net_file))
    x, y = net.getNode("C").getCoord()
    lon, lat = net.convertXY2LonLat(x, y)
    assert _metres(lat, lon, REF_LAT_DEG, REF_LON_DEG) < 0.5
    assert net.hasGeoProj()
    assert "+zone=15" in net._location["projParameter"]  # UTM 15N, as documented


def test_legs_have_two_lanes_at_24_6_mps_and_long_approaches(net_file: Path) -> None:
    net = sumolib.net.readNet(str(net_file))
    for leg in LEGS.values():
        for edge_id in (leg.ingress_edge, leg.egress_edge):
            edge = net.getEdge(edge_id)
            assert edge.getLaneNumber() == 2
            assert edge.getSpeed() == pytest.approx(24.6)
        assert net.getEdge(leg.ingress_edge).getLength() >= 800.0


def test_default_program_has_yellow_and_all_red(net_file: Path) -> None:
    net = sumolib.net.readNet(str(net_file), withPrograms=True)
    program = net.getTLS(TLS_ID).getPrograms()["0"]
    states = [p.state for p in program.getPhases()]
    assert any("y" in s for s in states)
    assert any(set(s) == {"r"} for s in states)


def test_build_is_cached_and_deterministic(net_file: Path, tmp_path: Path) -> None:
    mtime = net_file.stat().st_mtime_ns
    assert build_network(net_file.parent.parent) == net_file
    assert net_file.stat().st_mtime_ns == mtime  # not rebuilt
    other = build_network(tmp_path)
    assert other.read_bytes() == net_file.read_bytes()


@pytest.mark.processes
def test_cli_build_prints_the_network_path(tmp_path: Path) -> None:
    out = subprocess.run(
        [sys.executable, "-m", "hil.world", "build", "--out", str(tmp_path)],
        capture_output=True,
        text=True,
        check=True,
    )
    path = Path(out.stdout.strip())
    assert path.is_file() and path.suffix == ".xml" and tmp_path in path.parents
