"""Reading a recording's channels as Foxglove does: what its JSON Schema parser refuses, and
the protobuf messages of Foxglove's own types (the SDK's schemas are FileDescriptorSets),
decoded with the schema the channel carries."""

from __future__ import annotations

import json
from typing import Any, NoReturn

from google.protobuf import descriptor_pb2, descriptor_pool, message_factory
from google.protobuf.message import Message

SCALARS = ("boolean", "string", "number", "integer")


def foxglove_problems(schema: dict[str, Any], where: str = "") -> list[str]:
    """What Foxglove's and Lichtblick's JSON Schema parser (`parseJsonSchema` of
    @lichtblick/mcap-support) refuses: an object without properties, a property without one
    supported type, an untyped or nested array item."""
    if schema.get("type") != "object" or not isinstance(schema.get("properties"), dict):
        return [f"{where}: not an object with properties"]
    problems = []
    for name, prop in schema["properties"].items():
        at = f"{where}.{name}"
        if "oneOf" in prop:
            if not all(isinstance(alt.get("const"), int) for alt in prop["oneOf"]):
                problems.append(f"{at}: oneOf of other than numbers")
        elif prop.get("type") == "object":
            problems += foxglove_problems(prop, at)
        elif prop.get("type") == "array":
            item_type = prop.get("items", {}).get("type")
            if item_type == "object":
                problems += foxglove_problems(prop["items"], at + "[]")
            elif item_type not in SCALARS:
                problems.append(f"{at}: array of {item_type!r}")
        elif prop.get("type") not in SCALARS:
            problems.append(f"{at}: type {prop.get('type')!r}")
    return problems


def protobuf_message(schema_name: str, schema_data: bytes, data: bytes) -> Message:
    """A protobuf message decoded with its channel's schema (a FileDescriptorSet naming the
    message type `schema_name`); DecodeError if `data` is not one."""
    files = descriptor_pb2.FileDescriptorSet.FromString(schema_data)
    pool = descriptor_pool.DescriptorPool()
    for file in files.file:
        pool.Add(file)
    cls = message_factory.GetMessageClass(pool.FindMessageTypeByName(schema_name))
    message = cls()
    message.ParseFromString(data)
    return message


def channel_message(encoding: str, schema_name: str, schema_data: bytes, data: bytes) -> Any:
    """A channel's message as its encoding reads it: JSON (NaN and infinities refused, as
    JSON has none), or protobuf with the channel's schema."""
    if encoding == "protobuf":
        return protobuf_message(schema_name, schema_data, data)
    assert encoding == "json", encoding
    return json.loads(data, parse_constant=_refused)


def _refused(constant: str) -> NoReturn:
    raise ValueError(f"{constant} in JSON")
