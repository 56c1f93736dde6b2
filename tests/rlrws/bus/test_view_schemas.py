"""The decoded channels' schemas made from the message models and the DBC: a message the model
accepts is valid, one that lacks a required field or has a null where the model allows none
is refused, and Foxglove's parser reads every one of them."""

from __future__ import annotations

import copy
import json
from datetime import UTC, datetime
from typing import Any

import jsonschema
import pytest
from support.foxglove_schemas import foxglove_problems
from support.warning_messages import warning_message

from rlrws.bus import dbc, keys, view_schemas
from rlrws.bus.can_zenoh import encode_can_frame
from rlrws.bus.recording_views import can_message
from rlrws.common.types import Phase
from rlrws.j2735 import encode_frame
from rlrws.j2735.canonical import to_canonical
from rlrws.j2735.examples import rig_spat
from rlrws.j2735.frame import decode_raw
from rlrws.messages.base import BusMessage, MessageError
from rlrws.messages.can_frames import VehicleDynamics
from rlrws.messages.heartbeat import Heartbeat
from rlrws.messages.prediction import PredictionMessage
from rlrws.messages.truth import SignalGroupTruth, SignalTruth, VehiclesTruth
from rlrws.messages.warning import WarningMessage


def _warning() -> WarningMessage:
    return warning_message(
        t_s=1.0,
        value=42.0,
        advised_accel_mps2=-2.0,
        algorithm="rlrws",
        solver="qp",
        solver_status="solved",
        solve_ms=1.5,
        spat_stamp_s=None,
        plan_u=(None, 3.0),
    )


def _signal() -> SignalTruth:
    red = SignalGroupTruth(state=Phase.RED, min_end_s=3.0, max_end_s=3.0, likely_end_s=3.0)
    return SignalTruth(
        t_s=0.1,
        utc="2026-06-15T14:30:00.100000+00:00",
        tls_id="C",
        phase_index=2,
        ego_signal_group=2,
        signal_groups={2: red},
    )


def _vehicles() -> VehiclesTruth:
    return VehiclesTruth(
        t_s=0.1,
        utc="2026-06-15T14:30:00.100000+00:00",
        ego_id="ego",
        ego=None,
        lead=None,
        vehicles=(),
    )


def _prediction() -> PredictionMessage:
    return PredictionMessage(
        t_s=2.0, t0_s=2.0, horizons_s=(1.0,), ego_x_m=(-5.0,), ego_v_mps=(9.0,)
    )


MESSAGES: dict[str, BusMessage] = {
    keys.node_status("hub"): Heartbeat(name="hub", state="ok", counters={"sent": 1}),
    keys.TRUTH_SIGNAL: _signal(),
    keys.truth_signal("north"): _signal(),
    keys.TRUTH_VEHICLES: _vehicles(),
    keys.WARNER_WARNING: _warning(),
    keys.shadow_warning("baseline"): _warning(),
    keys.WARNER_PREDICTION: _prediction(),
}


def _json(message: BusMessage) -> dict[str, Any]:
    """A message as its subscribers read it: its payload's JSON."""
    body: dict[str, Any] = json.loads(message.to_json_bytes())
    return body


def _decoded(key: str, message: dict[str, Any]) -> dict[str, Any]:
    return {
        "publisher": "p",
        "seq": 0,
        "created_s": 0.1,
        "deliver_at_s": 0.2,
        "decoder": "json",
        "message": message,
    }


def _errors(key: str, body: dict[str, Any]) -> list[str]:
    schema = view_schemas.decoded_schema(key)
    return [e.message for e in jsonschema.Draft202012Validator(schema).iter_errors(body)]


@pytest.mark.parametrize("key", sorted(MESSAGES))
def test_a_message_its_model_accepts_is_valid(key: str) -> None:
    message = MESSAGES[key]
    assert view_schemas.model_of(key) is type(message)
    assert _errors(key, _decoded(key, _json(message))) == []


@pytest.mark.parametrize("key", sorted(MESSAGES))
def test_every_schema_is_valid_json_schema_that_foxglove_reads(key: str) -> None:
    schema = view_schemas.decoded_schema(key)
    jsonschema.Draft202012Validator.check_schema(schema)
    assert foxglove_problems(schema) == []
    assert "required" in schema["properties"]["message"]


@pytest.mark.parametrize(
    ("key", "field"),
    [
        (keys.node_status("hub"), "state"),
        (keys.TRUTH_SIGNAL, "signal_groups"),
        (keys.TRUTH_VEHICLES, "ego"),  # nullable, but not to be left out
        (keys.WARNER_WARNING, "value"),
        (keys.WARNER_PREDICTION, "ego_x_m"),
    ],
)
def test_a_required_field_left_out_is_refused(key: str, field: str) -> None:
    message = _json(MESSAGES[key])
    del message[field]
    assert _errors(key, _decoded(key, message)) == [f"'{field}' is a required property"]


@pytest.mark.parametrize(
    ("key", "path"),
    [
        (keys.node_status("hub"), ["name"]),
        (keys.TRUTH_SIGNAL, ["signal_groups", "2", "min_end_s"]),
        (keys.WARNER_WARNING, ["value"]),
        (keys.WARNER_WARNING, ["color"]),
        (keys.WARNER_PREDICTION, ["horizons_s", 0]),
    ],
)
def test_a_null_where_the_model_allows_none_is_refused(key: str, path: list[Any]) -> None:
    message = _json(MESSAGES[key])
    node = message
    for step in path[:-1]:
        node = node[step]
    node[path[-1]] = None
    with pytest.raises(MessageError):
        type(MESSAGES[key]).from_dict(message)  # the model refuses it
    assert _errors(key, _decoded(key, message))  # and so does the schema


@pytest.mark.parametrize(
    ("key", "field"),
    [
        (keys.node_status("hub"), "reason"),
        (keys.node_status("hub"), "t_s"),
        (keys.TRUTH_VEHICLES, "lead"),
        (keys.WARNER_WARNING, "spat_stamp_s"),
        (keys.WARNER_PREDICTION, "estimate"),
    ],
)
def test_a_null_the_model_allows_is_declared_and_valid(key: str, field: str) -> None:
    message = {**_json(MESSAGES[key]), field: None}
    type(MESSAGES[key]).from_dict(message)
    assert _errors(key, _decoded(key, message)) == []
    schema = view_schemas.decoded_schema(key)
    hidden = schema["properties"]["message"]["patternProperties"][f"^{field}$"]
    assert {"type": "null"} in hidden["anyOf"]  # nullable, said so


def test_a_payload_that_did_not_decode_has_its_hex_and_error_and_nothing_else() -> None:
    key = keys.WARNER_WARNING
    hex_body = {**_decoded(key, {}), "decoder": "hex", "hex": "00", "error": "bad"}
    del hex_body["message"]
    assert _errors(key, hex_body) == []
    del hex_body["error"]
    assert _errors(key, hex_body)
    no_message = _decoded(key, {})
    del no_message["message"]
    assert _errors(key, no_message)
    assert _errors(key, {**_decoded(key, _json(_warning())), "seq": None})


def test_a_key_without_a_model_has_a_json_object() -> None:
    assert view_schemas.model_of("probe/ready") is None
    schema = view_schemas.decoded_schema("probe/ready")
    assert schema["title"] == view_schemas.JSON_OBJECT
    assert _errors("probe/ready", _decoded("probe/ready", {"anything": [1, None]})) == []
    assert _errors("probe/ready", _decoded("probe/ready", [1]))  # type: ignore[arg-type]


@pytest.mark.parametrize("key", keys.V2X_KEYS)
def test_the_j2735_keys_have_the_canonical_frame_s_schema(key: str) -> None:
    schema = view_schemas.decoded_schema(key)
    assert schema["title"] == view_schemas.J2735_FRAME
    assert foxglove_problems(schema) == []
    spat = to_canonical(
        decode_raw(encode_frame(rig_spat(datetime(2026, 6, 15, 14, 30, tzinfo=UTC))))
    )
    body = {**_decoded(key, spat), "decoder": "j2735"}
    assert _errors(key, body) == []
    assert _errors(key, {**body, "decoder": "json"})


def _can(value: VehicleDynamics) -> dict[str, Any]:
    return can_message(encode_can_frame(dbc.encode(value)))


def test_a_can_frame_of_the_dbc_has_its_signals_and_its_own_id() -> None:
    key = keys.can("vehicle")
    frame = _can(VehicleDynamics(12.5, -0.5, False))
    body = {**_decoded(key, frame), "decoder": "can"}
    assert _errors(key, body) == []
    assert foxglove_problems(view_schemas.decoded_schema(key)) == []
    missing = copy.deepcopy(frame)
    del missing["signals"]["WheelSpeed"]
    assert _errors(key, {**body, "message": missing})
    other_id = {**frame, "arbitration_id": frame["arbitration_id"] + 1}
    assert _errors(key, {**body, "message": other_id})
    foreign = {k: v for k, v in frame.items() if k not in ("name", "signals")}
    assert _errors(key, {**body, "message": foreign}) == []  # a frame the DBC does not know


def test_a_nullable_or_untyped_property_is_moved_out_of_foxglove_s_sight() -> None:
    schema = {
        "type": "object",
        "properties": {
            "a": {"type": "number"},
            "b": {"anyOf": [{"type": "number"}, {"type": "null"}]},
            "c": {},
            "d": {"type": "array", "items": {"type": "array", "items": {"type": "number"}}},
            "e": {"enum": ["x", "y"]},
        },
        "required": ["a", "b"],
    }
    readable = view_schemas.foxglove_readable(schema)
    assert readable is not None
    assert set(readable["properties"]) == {"a", "e"}
    assert readable["properties"]["e"]["type"] == "string"
    assert set(readable["patternProperties"]) == {"^b$", "^c$", "^d$"}
    assert readable["required"] == ["a", "b"]
    validator = jsonschema.Draft202012Validator(readable)
    assert validator.is_valid({"a": 1.0, "b": None, "c": "?", "d": [[1.0]], "e": "x"})
    assert not validator.is_valid({"a": 1.0, "b": "text"})
    assert not validator.is_valid({"a": 1.0})
