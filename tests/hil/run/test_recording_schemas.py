"""A lockstep run's decoded recording against its schemas: every message of every channel is
valid against its channel's schema (a JSON Schema with `required`, or the Foxglove SDK's
protobuf type for the fixes), and the schemas of the keys with a model are the models'."""

from __future__ import annotations

import json

import jsonschema
import pytest
from mcap.reader import make_reader
from support.foxglove_schemas import foxglove_problems, protobuf_message
from support.shared_runs import SharedRuns

from rlrws.bus import view_schemas
from rlrws.bus.recording_views import FIX_SCHEMA

pytestmark = pytest.mark.hil


def test_every_message_of_a_lockstep_recording_is_valid_against_its_schema(
    shared_runs: SharedRuns,
) -> None:
    result = shared_runs.run_ok("single-red", decode=True)
    validators: dict[int, jsonschema.Draft202012Validator] = {}
    invalid: dict[str, list[str]] = {}
    counts: dict[str, int] = {}
    by_name: dict[str, str] = {}
    with (result.out_dir / "recording.mcap").open("rb") as f:
        for schema, channel, message in make_reader(f).iter_messages(log_time_order=False):
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
            by_name[channel.topic] = schema.name
            if schema.encoding == "protobuf":
                assert (schema.name, schema.data) == (FIX_SCHEMA.name, FIX_SCHEMA.data)
                assert protobuf_message(schema.name, schema.data, message.data).frame_id
                continue
            if schema.id not in validators:
                body = json.loads(schema.data)
                jsonschema.Draft202012Validator.check_schema(body)
                assert foxglove_problems(body) == [], channel.topic
                if not channel.topic.startswith("/raw/"):
                    assert "required" in body, channel.topic
                validators[schema.id] = jsonschema.Draft202012Validator(body)
            body = json.loads(message.data)
            errors = [e.message for e in validators[schema.id].iter_errors(body)]
            if errors:
                invalid.setdefault(channel.topic, errors)
            if body.get("decoder") == "hex":  # a run without faults sends what its models say
                invalid.setdefault(channel.topic, [body["error"]])
    assert not invalid, invalid
    assert len(counts) > 20 and "/fix/ego" in counts  # raw, decoded and the fixes
    models = {
        "/rig/truth/signal": "rlrws.SignalTruth",
        "/rig/truth/vehicles": "rlrws.VehiclesTruth",
        "/rlrws-warner/warner/warning": "rlrws.WarningMessage",
        "/rlrws-warner/warner/prediction": "rlrws.PredictionMessage",
        "/hub/node/hub/status": "rlrws.Heartbeat",
        "/obu-sim/can/vehicle": view_schemas.CAN_FRAME,
        "/rsu-sim/v2x/air": view_schemas.J2735_FRAME,
        "/obu-sim/obu/gnss": view_schemas.J2735_FRAME,
    }
    assert {t: by_name.get(t) for t in models} == models
