"""ObuState: relay range, radar lead, CAN signals, GNSS noise; truth schema errors."""

from __future__ import annotations

import math
from typing import Any

import pytest

from obu_sim.state import GnssNoise, ObuState, ground_distance_m
from rlrws.messages.base import MessageError
from rlrws.messages.truth import VehiclesTruth, VehicleTruth

RSU_LAT, RSU_LON = 44.7474, -93.3988
M_PER_DEG_LAT = 111_195.0


def vehicle(vid: str, south_of_rsu_m: float, **kw: Any) -> dict[str, Any]:
    """A vehicle's truth JSON, `south_of_rsu_m` south of the RSU, driving north."""
    fields: dict[str, Any] = dict(
        id=vid,
        role="other",
        connected=False,
        lat_deg=RSU_LAT - south_of_rsu_m / M_PER_DEG_LAT,
        lon_deg=RSU_LON,
        heading_deg=0.0,
        speed_mps=10.0,
        accel_mps2=-1.0,
        lane_id="S2C_0",
        lane_pos_m=100.0,
        x_m=-south_of_rsu_m,
        length_m=5.0,
    )
    fields.update(kw)
    return fields


def truth(*vehicles: dict[str, Any], lead: dict[str, Any] | None = None) -> VehiclesTruth:
    ego = next((v for v in vehicles if v["id"] == "ego"), None)
    return VehiclesTruth.from_dict(
        {
            "t_s": 1.0,
            "utc": "2026-06-01T12:00:01+00:00",
            "ego_id": "ego",
            "ego": ego,
            "lead": lead,
            "vehicles": list(vehicles),
            "collisions": [],
        }
    )


def state() -> ObuState:
    return ObuState("ego", RSU_LAT, RSU_LON, relay_range_m=500.0, radar_range_m=150.0)


def test_ground_distance_of_one_degree_latitude() -> None:
    assert ground_distance_m(0.0, 0.0, 1.0, 0.0) == pytest.approx(M_PER_DEG_LAT, rel=1e-4)


def test_relay_only_within_range_of_the_rsu() -> None:
    s = state()
    assert s.update(truth(vehicle("ego", 510.0)))
    assert not s.in_rsu_range()
    s.update(truth(vehicle("ego", 490.0)))
    assert s.in_rsu_range()


def test_missing_ego_emits_nothing() -> None:
    s = state()
    assert not s.update(truth(vehicle("other", 10.0)))
    assert s.dynamics() is None and s.radar_lead() is None and not s.in_rsu_range()


def test_radar_reports_the_lead_within_150_m() -> None:
    s = state()
    s.update(truth(vehicle("ego", 200.0), lead={"id": "a", "gap_m": 56.0, "speed_mps": 8.0}))
    lead = s.radar_lead()
    assert lead is not None and lead.valid
    assert lead.range_m == 56.0 and lead.range_rate_mps == pytest.approx(-2.0)


def test_no_radar_lead_beyond_150_m() -> None:
    s = state()
    s.update(truth(vehicle("ego", 200.0), lead={"id": "a", "gap_m": 151.0, "speed_mps": 8.0}))
    assert s.radar_lead() is None


def test_connected_vehicles_exclude_the_ego() -> None:
    s = state()
    s.update(
        truth(
            vehicle("ego", 100.0, connected=True),
            vehicle("cv", 50.0, connected=True),
            vehicle("legacy", 20.0),
        )
    )
    assert [v.id for v in s.connected_vehicles()] == ["cv"]


def test_dynamics_carry_the_truth_and_braking_presses_the_pedal() -> None:
    s = state()
    s.update(truth(vehicle("ego", 100.0, accel_mps2=-2.0)))
    d = s.dynamics()
    assert d is not None and d.speed_mps == 10.0 and d.accel_mps2 == -2.0 and d.brake_pressed
    s.update(truth(vehicle("ego", 100.0, accel_mps2=0.3)))
    d = s.dynamics()
    assert d is not None and not d.brake_pressed


def test_dynamics_are_built_once_a_truth() -> None:
    """CAN asks five times per truth: the same frame value until the next truth comes."""
    s = state()
    s.update(truth(vehicle("ego", 100.0, speed_mps=12.0)))
    first = s.dynamics()
    assert first is not None and s.dynamics() is first
    s.update(truth(vehicle("ego", 100.0, speed_mps=13.0)))
    second = s.dynamics()
    assert second is not None and second is not first and second.speed_mps == 13.0
    s.update(truth(vehicle("other", 100.0)))
    assert s.dynamics() is None


def test_gnss_noise_has_the_configured_sigma() -> None:
    noise = GnssNoise(sigma_m=0.1, seed=7)
    v = VehicleTruth.from_dict(vehicle("ego", 0.0))
    north = [(noise.fix(v).lat_deg - v.lat_deg) * M_PER_DEG_LAT for _ in range(2000)]
    sigma = math.sqrt(sum(n * n for n in north) / len(north))
    assert 0.09 < sigma < 0.11


def test_zero_sigma_is_the_truth() -> None:
    v = VehicleTruth.from_dict(vehicle("ego", 0.0))
    fix = GnssNoise(sigma_m=0.0, seed=1).fix(v)
    assert (fix.lat_deg, fix.lon_deg) == (v.lat_deg, v.lon_deg)


@pytest.mark.parametrize(
    ("bad", "field"),
    [
        ({"speed_mps": float("nan")}, "speed_mps"),
        ({"heading_deg": 400.0}, "heading_deg"),
        ({"lat_deg": "north"}, "lat_deg"),
        ({"id": ""}, "id"),
    ],
)
def test_bad_truth_names_the_field(bad: dict[str, Any], field: str) -> None:
    with pytest.raises(MessageError, match=field):
        truth(vehicle("ego", 0.0, **bad))
