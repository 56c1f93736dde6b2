"""Truth samples: what the rig constructs serialises to JSON that parses back to equal values;
a malformed sample is rejected naming the field."""

from __future__ import annotations

import json
import math

import pytest
from msgspec.structs import replace

from rlrws.common.types import Phase
from rlrws.messages.base import MessageError
from rlrws.messages.truth import (
    LeadTruth,
    PhaseInterval,
    SignalGroupTruth,
    SignalTruth,
    VehiclesTruth,
    VehicleTruth,
)


def _vehicle(vid: str, x_m: float | None) -> VehicleTruth:
    return VehicleTruth(
        id=vid,
        role="ego" if vid == "ego" else "other",
        connected=True,
        lat_deg=44.74,
        lon_deg=-93.40,
        heading_deg=359.5,
        speed_mps=12.25,
        accel_mps2=-0.1,
        lane_id="S2C_0",
        lane_pos_m=12.0,
        x_m=x_m,
        length_m=5.0,
    )


def _signal() -> SignalTruth:
    red = SignalGroupTruth(
        state=Phase.RED,
        min_end_s=30.0,
        max_end_s=30.0,
        likely_end_s=30.0,
        next=(PhaseInterval(state=Phase.GREEN, start_s=30.0, end_s=60.0),),
    )
    return SignalTruth(
        t_s=0.1,
        utc="2026-06-15T14:30:00.100000+00:00",
        tls_id="C",
        phase_index=2,
        ego_signal_group=2,
        signal_groups={2: red},
    )


def test_signal_round_trip() -> None:
    sent = _signal()
    payload = sent.to_json_bytes()
    assert b'"signal_groups":{"2":{"state":"R"' in payload  # compact, keyed by the number
    assert SignalTruth.from_json(payload) == SignalTruth.from_dict(sent.to_dict())


def test_vehicles_round_trip_keeps_a_vehicle_off_the_route() -> None:
    ego, other = _vehicle("ego", -100.0), _vehicle("cross1", None)
    sent = VehiclesTruth(
        t_s=0.1,
        utc="2026-06-15T14:30:00.100000+00:00",
        ego_id="ego",
        ego=ego,
        lead=LeadTruth(id="lead1", gap_m=20.0, speed_mps=11.0),
        vehicles=(ego, other),
        collisions=(),
    )
    back = VehiclesTruth.from_json(sent.to_json_bytes())
    assert back.vehicles[1].x_m is None and back.ego == back.vehicles[0]
    assert back.lead is not None and back.lead.gap_m == 20.0


@pytest.mark.parametrize(
    ("path", "value", "field"),
    [
        (("signal_groups", "2", "min_end_s"), 31.0, "end times out of order"),
        (("signal_groups", "2", "state"), "blue", "state"),
        (("t_s",), None, "t_s"),
        (("phase_index",), "two", "phase_index"),
    ],
)
def test_a_malformed_signal_names_the_field(
    path: tuple[str, ...], value: object, field: str
) -> None:
    body = json.loads(_signal().to_json_bytes())
    target = body
    for key in path[:-1]:
        target = target[key]
    target[path[-1]] = value
    with pytest.raises(MessageError, match=field):
        SignalTruth.from_dict(body)


def test_a_sample_without_groups_is_rejected() -> None:
    body = json.loads(_signal().to_json_bytes())
    body["signal_groups"] = {}
    with pytest.raises(MessageError, match="signal_groups"):
        SignalTruth.from_dict(body)


@pytest.mark.parametrize("accel_mps2", [1e-05, -7.39e-07, 1.2345678901234567e16, 0.1 + 0.2, -0.0])
def test_a_number_reads_back_to_the_bit(accel_mps2: float) -> None:
    """The simulators see the rig's doubles exactly, whatever their text (`1e-05` is written
    `0.00001`)."""
    sent = replace(_vehicle("ego", -100.0), accel_mps2=accel_mps2)
    back = VehicleTruth.from_json(sent.to_json_bytes())
    assert math.copysign(1.0, back.accel_mps2) == math.copysign(1.0, accel_mps2)
    assert back.accel_mps2 == accel_mps2 and back == sent


def test_a_corrupted_sample_is_an_error_naming_the_message() -> None:
    with pytest.raises(MessageError, match="VehiclesTruth: .*truncated"):
        VehiclesTruth.from_json(_signal().to_json_bytes()[:40])
    with pytest.raises(MessageError, match=r"SignalTruth: .*\$\.signal_groups"):
        SignalTruth.from_json(_signal().to_json_bytes().replace(b'"R"', b'"blue"'))
