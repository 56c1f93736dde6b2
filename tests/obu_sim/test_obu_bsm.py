"""BsmBuilder: a BSM round-trips with the fix, a stable id and a per-vehicle MsgCount."""

from __future__ import annotations

from datetime import UTC, datetime, timedelta

import pytest

from obu_sim.bsm import BsmBuilder, temp_id
from obu_sim.state import GnssNoise
from rlrws.j2735 import Bsm, decode_frame, encode_frame
from rlrws.messages.truth import VehicleTruth

T0 = datetime(2026, 6, 1, 12, 0, 0, tzinfo=UTC)


def utc_at(t_s: float) -> datetime:
    return T0 + timedelta(seconds=t_s)


def vehicle(vid: str) -> VehicleTruth:
    return VehicleTruth(
        id=vid,
        role="ego",
        connected=True,
        lat_deg=44.74,
        lon_deg=-93.3988,
        heading_deg=359.99,
        speed_mps=13.4,
        accel_mps2=-2.5,
        lane_id="S2C_0",
        lane_pos_m=100.0,
        x_m=-250.0,
        length_m=4.8,
    )


def test_bsm_round_trip() -> None:
    builder = BsmBuilder(utc_at, position_sigma_m=0.1)
    v = vehicle("ego")
    fix = GnssNoise(0.1, seed=3).fix(v)
    msg = decode_frame(encode_frame(builder.build(v, fix, now_s=12.345)))
    assert isinstance(msg, Bsm)
    core = msg.core
    assert core.temp_id == temp_id("ego") and core.msg_count == 0
    assert core.dsecond_ms == 12345
    assert core.lat_deg == pytest.approx(fix.lat_deg, abs=1e-7)
    assert core.lon_deg == pytest.approx(fix.lon_deg, abs=1e-7)
    assert core.speed_mps == pytest.approx(13.4, abs=0.02)
    assert core.heading_deg == pytest.approx(359.99, abs=0.0125)
    assert core.accel_long_mps2 == pytest.approx(-2.5, abs=0.01)
    assert core.length_m == pytest.approx(4.8, abs=0.01)


def test_msg_count_is_per_vehicle_and_wraps() -> None:
    builder = BsmBuilder(utc_at, position_sigma_m=0.1)
    a, b = vehicle("a"), vehicle("b")
    fix = GnssNoise(0.0, seed=0).fix(a)
    counts = [builder.build(a, fix, 0.0).core.msg_count for _ in range(129)]
    assert counts[:3] == [0, 1, 2] and counts[128] == 0
    assert builder.build(b, fix, 0.0).core.msg_count == 0
    assert temp_id("a") != temp_id("b") and len(temp_id("a")) == 4
