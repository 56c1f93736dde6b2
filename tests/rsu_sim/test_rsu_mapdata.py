"""The RSU's MAP: built from the geometry file, a vehicle on it matches its lane and group."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest

from rlrws.j2735 import MapData, decode_frame, encode_frame
from rlrws.j2735.matching import MapMatcher
from rlrws.messages.geometry import GeometryError, load_geometry_file
from rsu_sim.mapdata import build_map

REF = (44.7474, -93.3988)
M_PER_DEG_LAT = 111_132.0


def geometry_json() -> dict[str, Any]:
    """One northbound ingress lane ending 10 m south of the reference, one egress lane."""
    lat0, lon0 = REF
    bar = lat0 - 10.0 / M_PER_DEG_LAT
    return {
        "net_file": "x.net.xml",
        "intersection_id": 1821,
        "ref_lat_deg": lat0,
        "ref_lon_deg": lon0,
        "tls_id": "C",
        "ingress": [
            {
                "lane_id": "S2C_0",
                "map_lane_id": 1,
                "leg": "south",
                "approach_id": 1,
                "signal_group": 2,
                "length_m": 300.0,
                "width_m": 3.6,
                "nodes_latlon": [
                    [bar, lon0],
                    [bar - 150.0 / M_PER_DEG_LAT, lon0],
                    [bar - 300.0 / M_PER_DEG_LAT, lon0],
                ],
                "links": [
                    {
                        "egress_lane_id": "C2N_0",
                        "egress_map_lane_id": 15,
                        "signal_group": 2,
                        "link_index": 0,
                        "direction": "s",
                    }
                ],
            }
        ],
        "egress": [
            {
                "lane_id": "C2N_0",
                "map_lane_id": 15,
                "leg": "north",
                "approach_id": 3,
                "width_m": 3.6,
                "nodes_latlon": [
                    [lat0 + 10.0 / M_PER_DEG_LAT, lon0],
                    [lat0 + 300.0 / M_PER_DEG_LAT, lon0],
                ],
            }
        ],
    }


def write(tmp_path: Path, body: object) -> Path:
    path = tmp_path / "geometry.json"
    path.write_text(json.dumps(body))
    return path


def test_map_round_trip_matches_the_ego_lane(tmp_path: Path) -> None:
    geometry = load_geometry_file(write(tmp_path, geometry_json()))
    msg = decode_frame(encode_frame(build_map(geometry)))
    assert isinstance(msg, MapData)
    lat = REF[0] - 110.0 / M_PER_DEG_LAT  # 100 m before the stop bar
    result = MapMatcher(msg).match(lat, REF[1], heading_deg=0.0)
    assert result.on_ingress and result.lane_id == 1 and result.signal_group == 2
    assert result.distance_to_stop_bar_m == pytest.approx(100.0, abs=0.5)


def test_missing_file_is_named(tmp_path: Path) -> None:
    with pytest.raises(GeometryError, match="nope.json"):
        load_geometry_file(tmp_path / "nope.json")


def test_bad_geometry_names_the_field(tmp_path: Path) -> None:
    body = geometry_json()
    del body["ingress"][0]["nodes_latlon"]
    with pytest.raises(GeometryError, match="nodes_latlon"):
        load_geometry_file(write(tmp_path, body))
