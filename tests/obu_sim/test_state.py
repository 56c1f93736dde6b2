"""ObuState: relay range, radar lead selection, CAN signals, GNSS noise."""

from __future__ import annotations

import math

import pytest
from pydantic import ValidationError

from obu_sim.state import GnssNoise, ObuState, ground_distance_m
from obu_sim.truth import VehiclesTruth, VehicleTruth

RSU_LAT, RSU_LON = 42.3, -83.7
M_PER_DEG_LAT = 111_195.0


def vehicle(vid: str, along_m: float, lane: str = "in_0", **kw: object) -> VehicleTruth:
    """A vehicle south of the RSU, driving north, its front `along_m` into a 500 m lane."""
    lat = RSU_LAT - (500.0 - along_m) / M_PER_DEG_LAT
    fields = dict(
        vehicle_id=vid,
        lat_deg=lat,
        lon_deg=RSU_LON,
        heading_deg=0.0,
        speed_mps=10.0,
        accel_mps2=-1.0,
        lane=lane,
        along_m=along_m,
    )
    fields.update(kw)
    return VehicleTruth.model_validate(fields)


def state() -> ObuState:
    return ObuState("ego", RSU_LAT, RSU_LON, relay_range_m=500.0, radar_range_m=150.0)


def test_ground_distance_of_one_degree_latitude() -> None:
    assert ground_distance_m(0.0, 0.0, 1.0, 0.0) == pytest.approx(M_PER_DEG_LAT, rel=1e-4)


def test_relay_only_within_range_of_the_rsu() -> None:
    s = state()
    assert s.update(VehiclesTruth(t_s=0.0, vehicles=(vehicle("ego", -10.0),)))
    assert not s.in_rsu_range()
    s.update(VehiclesTruth(t_s=1.0, vehicles=(vehicle("ego", 10.0),)))
    assert s.in_rsu_range()


def test_missing_ego_emits_nothing() -> None:
    s = state()
    assert not s.update(VehiclesTruth(t_s=0.0, vehicles=(vehicle("other", 10.0),)))
    assert s.dynamics() is None and s.radar_lead() is None and not s.in_rsu_range()


def test_radar_picks_the_nearest_lead_on_the_ego_lane_within_150_m() -> None:
    s = state()
    s.update(
        VehiclesTruth(
            t_s=0.0,
            vehicles=(
                vehicle("ego", 100.0),
                vehicle("far", 300.0, speed_mps=12.0),
                vehicle("near", 160.0, speed_mps=8.0, length_m=4.0),
                vehicle("behind", 50.0),
                vehicle("other_lane", 120.0, lane="in_1"),
            ),
        )
    )
    lead = s.radar_lead()
    assert lead is not None and lead.valid
    assert lead.range_m == pytest.approx(56.0)
    assert lead.range_rate_mps == pytest.approx(-2.0)


def test_no_radar_lead_beyond_150_m() -> None:
    s = state()
    s.update(VehiclesTruth(t_s=0.0, vehicles=(vehicle("ego", 0.0), vehicle("a", 160.0))))
    assert s.radar_lead() is None


def test_connected_vehicles_exclude_the_ego() -> None:
    s = state()
    s.update(
        VehiclesTruth(
            t_s=0.0,
            vehicles=(
                vehicle("ego", 0.0, connected=True),
                vehicle("cv", 50.0, connected=True),
                vehicle("legacy", 80.0),
            ),
        )
    )
    assert [v.vehicle_id for v in s.connected_vehicles()] == ["cv"]


def test_dynamics_carry_the_truth() -> None:
    s = state()
    s.update(VehiclesTruth(t_s=0.0, vehicles=(vehicle("ego", 0.0, brake_pressed=True),)))
    d = s.dynamics()
    assert d is not None and d.speed_mps == 10.0 and d.accel_mps2 == -1.0 and d.brake_pressed


def test_gnss_noise_has_the_configured_sigma() -> None:
    noise = GnssNoise(sigma_m=0.1, seed=7)
    v = vehicle("ego", 0.0)
    north = [(noise.fix(v).lat_deg - v.lat_deg) * M_PER_DEG_LAT for _ in range(2000)]
    sigma = math.sqrt(sum(n * n for n in north) / len(north))
    assert 0.09 < sigma < 0.11


def test_zero_sigma_is_the_truth() -> None:
    v = vehicle("ego", 0.0)
    fix = GnssNoise(sigma_m=0.0, seed=1).fix(v)
    assert (fix.lat_deg, fix.lon_deg) == (v.lat_deg, v.lon_deg)


@pytest.mark.parametrize(
    "bad", [{"speed_mps": float("nan")}, {"heading_deg": 400.0}, {"extra": 1}, {"lane": None}]
)
def test_bad_truth_names_the_field(bad: dict[str, object]) -> None:
    with pytest.raises(ValidationError, match=next(iter(bad))):
        vehicle("ego", 0.0, **bad)
