"""Truth samples: what the rig constructs serialises to JSON that parses back to equal values;
a malformed sample is rejected naming the field."""

from __future__ import annotations

import json

import pytest
from pydantic import ValidationError

from rlrws.common.types import Phase
from rlrws.messages.truth import (
    LeadTruth,
    PhaseInterval,
    SignalGroupTruth,
    SignalTruth,
    VehiclesTruth,
    VehicleTruth,
)


def _vehicle(vid: str, x_m: float | None) -> VehicleTruth:
    return VehicleTruth.model_construct(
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
    red = SignalGroupTruth.model_construct(
        state=Phase.RED,
        min_end_s=30.0,
        max_end_s=30.0,
        likely_end_s=30.0,
        next=(PhaseInterval.model_construct(state=Phase.GREEN, start_s=30.0, end_s=60.0),),
    )
    return SignalTruth.model_construct(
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
    assert b'"signal_groups": {"2": {"state": "R"' in payload  # the standard library's JSON
    assert SignalTruth.model_validate_json(payload) == SignalTruth.model_validate(sent.model_dump())


def test_vehicles_round_trip_keeps_a_vehicle_off_the_route() -> None:
    ego, other = _vehicle("ego", -100.0), _vehicle("cross1", None)
    sent = VehiclesTruth.model_construct(
        t_s=0.1,
        utc="2026-06-15T14:30:00.100000+00:00",
        ego_id="ego",
        ego=ego,
        lead=LeadTruth.model_construct(id="lead1", gap_m=20.0, speed_mps=11.0),
        vehicles=(ego, other),
        collisions=(),
    )
    back = VehiclesTruth.model_validate_json(sent.to_json_bytes())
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
    with pytest.raises(ValidationError, match=field):
        SignalTruth.model_validate(body)


def test_a_sample_without_groups_is_rejected() -> None:
    body = json.loads(_signal().to_json_bytes())
    body["signal_groups"] = {}
    with pytest.raises(ValidationError, match="signal_groups"):
        SignalTruth.model_validate(body)
