"""The vehicle DBC: every frame round-trips, and bad bytes or values are named errors."""

from __future__ import annotations

import math

import can
import pytest

from rlrws.bus.dbc import DbcError, decode, encode, frame_id, vehicle_dbc
from rlrws.common.types import WarningStatus
from rlrws.messages.can_frames import ClusterWarning, RadarLead, VehicleDynamics


def test_dbc_defines_the_three_frames_with_their_cycle_times() -> None:
    cycles = {m.name: m.cycle_time for m in vehicle_dbc().messages}
    assert cycles == {"VEHICLE_DYNAMICS": 20, "RADAR_LEAD": 50, "RLRWS_WARNING": 1000}


@pytest.mark.parametrize(
    "value",
    [
        VehicleDynamics(speed_mps=13.89, accel_mps2=-3.125, brake_pressed=True),
        RadarLead(range_m=42.5, range_rate_mps=-1.25, valid=True),
        RadarLead(range_m=0.0, range_rate_mps=0.0, valid=False),
        ClusterWarning(
            value=55.5,
            advised_accel_mps2=-2.775,
            diameter=0.62,
            color="yellow",
            status=WarningStatus.DEGRADED,
            algorithm="baseline",
        ),
    ],
)
def test_round_trip(value: VehicleDynamics | RadarLead | ClusterWarning) -> None:
    msg = encode(value, timestamp_s=1.5)
    assert msg.arbitration_id == frame_id(type(value))
    assert msg.timestamp == 1.5
    back = decode(msg)
    assert type(back) is type(value)
    for name in value.__slots__:
        a, b = getattr(value, name), getattr(back, name)
        if isinstance(a, float):
            assert math.isclose(a, b, abs_tol=0.006), name
        else:
            assert a == b, name


def test_unknown_id_is_not_ours() -> None:
    assert decode(can.Message(arbitration_id=0x7FF, data=bytes(8), is_extended_id=False)) is None


def test_truncated_frame_is_a_dbc_error() -> None:
    msg = can.Message(arbitration_id=frame_id(RadarLead), data=b"\x01", is_extended_id=False)
    with pytest.raises(DbcError, match="RADAR_LEAD"):
        decode(msg)


def test_undefined_status_is_a_dbc_error() -> None:
    data = bytearray(8)
    data[6] = 0b111 << 2  # Status bits 50..52 set to 7, which the DBC does not define
    msg = can.Message(arbitration_id=frame_id(ClusterWarning), data=data, is_extended_id=False)
    with pytest.raises(DbcError, match="RLRWS_WARNING"):
        decode(msg)


@pytest.mark.parametrize("speed", [float("nan"), -1.0, 1000.0])
def test_bad_values_do_not_encode(speed: float) -> None:
    with pytest.raises(DbcError, match="VEHICLE_DYNAMICS"):
        encode(VehicleDynamics(speed_mps=speed, accel_mps2=0.0, brake_pressed=False))


def test_repeated_frames_keep_their_own_timestamps_and_errors_repeat() -> None:
    value = VehicleDynamics(speed_mps=12.5, accel_mps2=-0.8, brake_pressed=True)
    first, again = encode(value, timestamp_s=1.0), encode(value, timestamp_s=1.02)
    assert (first.timestamp, again.timestamp) == (1.0, 1.02)
    assert first.data == again.data and decode(again) == decode(first)
    assert decode(first) == VehicleDynamics(12.5, -0.8, True)
    bad = VehicleDynamics(speed_mps=float("nan"), accel_mps2=0.0, brake_pressed=False)
    for _ in range(2):  # a failure is never remembered as a result
        with pytest.raises(DbcError, match="not finite"):
            encode(bad)
    short = can.Message(arbitration_id=first.arbitration_id, data=b"\x01", is_extended_id=False)
    for _ in range(2):
        with pytest.raises(DbcError):
            decode(short)
