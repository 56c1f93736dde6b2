"""The JSON Schemas of a recording's decoded channels, made from what defines each message.

A decoded channel `/<publisher>/<key>` (`rlrws.bus.recording_views`) carries the envelope
(publisher, seq, created_s, deliver_at_s, decoder) and the message, or `hex` and `error` for a
payload that does not decode. Its schema is known from the key alone, before any message:

- the rig's own JSON messages, from their models in `rlrws.messages` (`msgspec.json.schema`
  of the `BusMessage` struct; `MODELS`): the truth, the warnings (the warner's and the
  shadows'), the prediction, every node's heartbeat. A payload on such a key is decoded with
  its model, so a message the view shows as `message` is one the model accepts;
- the J2735 keys (`keys.V2X_KEYS`), from the ASN.1 types: the canonical JSON of a
  MessageFrame (`rlrws.j2735.canonical_schema`, which walks the compiled type tree as the
  conversion does);
- the CAN frames (`can/*`), from the DBC (`rlrws.bus.dbc`): the frame's fields, and for each
  of the DBC's frames its name, id and signals;
- any other JSON key (`demo/*`, a user's): a JSON object, nothing more said. Every bus
  payload of the rig with a model has a `BusMessage` one; no bus key carries a pydantic
  model's JSON (those are files: the geometry, the settings).

So a live view advertises each channel once, with the schema its recording gets.

Foxglove and Lichtblick read a schema with a small parser (`parseJsonSchema` of their
mcap-support): every property must have one `type` (an object with `properties`, an array of
typed, non-array `items`) and a property with a `oneOf` (but of numbers), a type list, `null`
or no type at all (an `anyOf` alone) makes the whole channel unreadable; an object's own
`anyOf` (the envelope's two forms, a CAN frame's) it does not read. `foxglove_readable`
therefore keeps in `properties` what that parser reads and moves every other property (a
nullable field, `Any`, an array of nullable numbers) to `patternProperties` under its exact
name, which the parser never looks at and a JSON Schema validator checks as strictly.
`required` lists both kinds.
"""

from __future__ import annotations

import re
from functools import cache
from typing import Any

import msgspec

from rlrws.bus import keys
from rlrws.bus.dbc import vehicle_dbc
from rlrws.j2735.canonical_schema import frame_schema
from rlrws.messages.base import BusMessage
from rlrws.messages.heartbeat import Heartbeat
from rlrws.messages.prediction import PredictionMessage
from rlrws.messages.truth import SignalTruth, VehiclesTruth
from rlrws.messages.warning import WarningMessage

MODELS: tuple[tuple[re.Pattern[str], type[BusMessage]], ...] = (
    (re.compile(r"node/[^/]+/status"), Heartbeat),
    (re.compile(re.escape(keys.TRUTH_SIGNAL) + r"(/[^/]+)?"), SignalTruth),
    (re.compile(re.escape(keys.TRUTH_VEHICLES)), VehiclesTruth),
    (re.compile(re.escape(keys.WARNER_WARNING) + r"|shadow/[^/]+/warning"), WarningMessage),
    (re.compile(re.escape(keys.WARNER_PREDICTION)), PredictionMessage),
)
"""The bus keys whose payload is a model's JSON, and the model (full matches of the key)."""
JSON_OBJECT = "rlrws.JsonObject"
"""The schema name of a JSON key without a model."""
CAN_FRAME = "rlrws.CanFrame"
"""The schema name of the CAN keys."""
J2735_FRAME = "j2735.MessageFrame"
"""The schema name of the J2735 keys (canonical JSON)."""
JSON_SCHEMA_DRAFT = "https://json-schema.org/draft/2020-12/schema"
"""The draft of every schema here (msgspec's and the `patternProperties` they rely on)."""
_SCALARS = ("boolean", "string", "number", "integer")


@cache
def model_of(key: str) -> type[BusMessage] | None:
    """The model of the payloads on `key`, None for a key without one."""
    for pattern, model in MODELS:
        if pattern.fullmatch(key):
            return model
    return None


def _inlined(node: Any, defs: dict[str, Any], seen: tuple[str, ...] = ()) -> Any:
    """`node` with every `$ref` into `defs` replaced by its definition and every enum typed
    (the models have no recursive types; one raises ValueError rather than looping)."""
    if isinstance(node, list):
        return [_inlined(v, defs, seen) for v in node]
    if not isinstance(node, dict):
        return node
    ref = node.get("$ref")
    if isinstance(ref, str):
        name = ref.removeprefix("#/$defs/")
        if name in seen:
            raise ValueError(f"recursive type {name} has no inlined schema")
        rest = {k: v for k, v in node.items() if k != "$ref"}
        return _inlined({**defs[name], **rest}, defs, (*seen, name))
    return _typed_enum({k: _inlined(v, defs, seen) for k, v in node.items() if k != "$defs"})


def _typed_enum(node: dict[str, Any]) -> dict[str, Any]:
    """An `enum` without a `type` (msgspec's Literal and Enum) given the type of its values,
    when they share one."""
    values = node.get("enum")
    if "type" in node or not isinstance(values, list) or not values:
        return node
    for kind, python in (("string", str), ("integer", int)):
        if all(type(v) is python for v in values):
            return {**node, "type": kind}
    return node


def foxglove_readable(node: dict[str, Any]) -> dict[str, Any] | None:
    """A schema (refs inlined) in the form Foxglove's parser reads, or None for one it cannot
    read as a property (see the module's docstring); validates exactly what `node` does."""
    node = _typed_enum(node)
    if "oneOf" in node or ("anyOf" in node and "type" not in node):
        return None  # the parser refuses a property's oneOf (but of numbers) and reads no anyOf
    kind = node.get("type")
    if kind in _SCALARS:
        return node
    if kind == "array":
        items = node.get("items")
        readable = foxglove_readable(items) if isinstance(items, dict) else None
        if readable is None or readable["type"] == "array":
            return None
        return {**node, "items": readable}
    if kind != "object":
        return None  # no type (Any), a type list, null
    properties: dict[str, Any] = {}
    hidden: dict[str, Any] = dict(node.get("patternProperties", {}))
    for name, sub in node.get("properties", {}).items():
        readable = foxglove_readable(sub)
        if readable is None:
            hidden[f"^{re.escape(name)}$"] = sub
        else:
            properties[name] = readable
    out = {**node, "properties": properties}
    if hidden:
        out["patternProperties"] = hidden
    return out


@cache
def model_schema(model: type[BusMessage]) -> dict[str, Any]:
    """The JSON Schema of a model's JSON (`msgspec.json.schema`), refs inlined and in
    Foxglove's readable form, `required` as the model requires."""
    generated = msgspec.json.schema(model)
    readable = foxglove_readable(_inlined(generated, generated.get("$defs", {})))
    if readable is None or readable.get("type") != "object":
        raise ValueError(f"{model.__name__} is not a JSON object")
    return readable


@cache
def can_frame_schema() -> dict[str, Any]:
    """The decoded CAN frame: its fields, and for a frame of the DBC its name, id and signals
    (or `signals_error` where its bytes do not decode); a frame not in the DBC has its fields
    only. Each DBC frame's signals are required, its own id goes with its name."""
    dbc = vehicle_dbc()
    signals: dict[str, Any] = {}
    frames = []
    for message in dbc.messages:
        for signal in message.signals:
            unit = f" [{signal.unit}]" if signal.unit else ""
            signals[signal.name] = {"type": "number", "description": f"{message.name}{unit}"}
        frames.append(
            {
                "required": ["name", "signals"],
                "properties": {
                    "name": {"const": message.name},
                    "arbitration_id": {"const": message.frame_id},
                    "signals": {
                        "required": [s.name for s in message.signals if s.multiplexer_ids is None]
                    },
                },
            }
        )
    return {
        "type": "object",
        "properties": {
            "arbitration_id": {"type": "integer", "minimum": 0},
            "is_extended_id": {"type": "boolean"},
            "is_fd": {"type": "boolean"},
            "is_remote_frame": {"type": "boolean"},
            "dlc": {"type": "integer", "minimum": 0},
            "data": {"type": "string", "description": "the frame's bytes in hex"},
            "timestamp": {"type": "number"},
            "name": {"type": "string", "enum": [m.name for m in dbc.messages]},
            "signals": {"type": "object", "properties": signals},
            "signals_error": {"type": "string"},
        },
        "required": [
            "arbitration_id",
            "is_extended_id",
            "is_fd",
            "is_remote_frame",
            "dlc",
            "data",
            "timestamp",
        ],
        "anyOf": [
            {"not": {"required": ["name"]}},
            {"required": ["name", "signals_error"]},
            *frames,
        ],
    }


def envelope(title: str, decoder: str, message: dict[str, Any]) -> dict[str, Any]:
    """The schema of a decoded channel: the envelope around `message` (decoder `decoder`), or
    around `hex` and `error` (decoder `hex`) for a payload that does not decode."""
    return {
        "$schema": JSON_SCHEMA_DRAFT,
        "title": title,
        "type": "object",
        "properties": {
            "publisher": {"type": "string"},
            "seq": {"type": "integer", "minimum": 0},
            "created_s": {"type": "number", "description": "on the run clock"},
            "deliver_at_s": {"type": "number", "description": "on the run clock"},
            "decoder": {"type": "string", "enum": [decoder, "hex"]},
            "message": message,
            "hex": {"type": "string", "description": "the payload that did not decode"},
            "error": {"type": "string", "description": "why it did not"},
        },
        "required": ["publisher", "seq", "created_s", "deliver_at_s", "decoder"],
        "anyOf": [
            {"properties": {"decoder": {"const": decoder}}, "required": ["message"]},
            {"properties": {"decoder": {"const": "hex"}}, "required": ["hex", "error"]},
        ],
    }


def decoded_schema(key: str) -> dict[str, Any]:
    """The schema of `key`'s decoded channel."""
    if key in keys.V2X_KEYS:
        return _j2735_envelope()
    if key.startswith("can/"):
        return _can_envelope()
    model = model_of(key)
    if model is None:
        return _json_object_envelope()
    return _model_envelope(model)


@cache
def _model_envelope(model: type[BusMessage]) -> dict[str, Any]:
    schema = model_schema(model)
    return envelope(f"rlrws.{model.__name__}", "json", schema)


@cache
def _j2735_envelope() -> dict[str, Any]:
    readable = foxglove_readable(frame_schema())
    if readable is None:
        raise ValueError("the canonical MessageFrame is not a JSON object")
    return envelope(J2735_FRAME, "j2735", readable)


@cache
def _can_envelope() -> dict[str, Any]:
    return envelope(CAN_FRAME, "can", can_frame_schema())


@cache
def _json_object_envelope() -> dict[str, Any]:
    return envelope(JSON_OBJECT, "json", {"type": "object", "properties": {}})
