"""Reading a recording's channels as Foxglove does: what its JSON Schema parser refuses, and
the protobuf messages of Foxglove's own types (the SDK's schemas are FileDescriptorSets),
decoded with the schema the channel carries."""

from __future__ import annotations

import base64
import json
import re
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


def schema_at(schema: dict[str, Any], fields: list[str]) -> dict[str, Any]:
    """The schema of the value at `fields` (a layout's message path after its topic), through
    declared properties, the exact-name `patternProperties` of fields Foxglove's parser does
    not read (a nullable field), a map's `additionalProperties` and the non-null branch of a
    nullable value; KeyError naming the field where the schema says nothing of it."""
    node = schema
    for name in fields:
        node = _not_null(node)
        if name in node.get("properties", {}):
            node = node["properties"][name]
        elif f"^{re.escape(name)}$" in node.get("patternProperties", {}):
            node = node["patternProperties"][f"^{re.escape(name)}$"]
        elif isinstance(node.get("additionalProperties"), dict):
            node = node["additionalProperties"]
        else:
            raise KeyError(name)
    return _not_null(node)


def _not_null(node: dict[str, Any]) -> dict[str, Any]:
    branches = [b for b in node.get("anyOf", []) if b.get("type") != "null"]
    return branches[0] if len(branches) == 1 else node


def schema_value(encoding: str, data: bytes | str) -> Any:
    """A schema as a recording holds it (bytes) and as a live client is advertised it (text;
    a protobuf FileDescriptorSet in base64, as the protocol sends a binary schema), in one
    form: a JSON Schema parsed, a FileDescriptorSet as its bytes."""
    if encoding == "protobuf":
        return data if isinstance(data, bytes) else base64.b64decode(data)
    return json.loads(data)
