"""Schemas inferred from a channel's messages: every message valid, in Foxglove's subset."""

from __future__ import annotations

from typing import Any

import jsonschema
import pytest

from rlrws.bus.json_schema import SchemaBuilder


def _schema(*messages: dict[str, Any]) -> dict[str, Any]:
    builder = SchemaBuilder()
    for message in messages:
        builder.observe(message)
    schema = builder.schema("t", "what it is")
    for message in messages:
        jsonschema.validate(message, schema, jsonschema.Draft202012Validator)
    return schema


def test_fields_of_one_type_are_declared_with_it() -> None:
    schema = _schema(
        {"a": 1, "b": 1.5, "c": "x", "d": True, "e": {"f": [1, 2]}, "g": [{"h": "y"}]},
        {"a": 2, "b": 2, "c": "z", "d": False, "e": {"f": [], "i": 0.5}, "g": []},
    )
    assert schema["title"] == "t" and schema["description"] == "what it is"
    assert schema["type"] == "object"
    props = schema["properties"]
    assert props["a"] == {"type": "integer"}
    assert props["b"] == {"type": "number"}  # an integer where a float was: a number
    assert props["c"] == {"type": "string"} and props["d"] == {"type": "boolean"}
    assert props["e"]["properties"] == {
        "f": {"type": "array", "items": {"type": "integer"}},
        "i": {"type": "number"},  # in one message only: declared, not required
    }
    assert props["g"]["items"]["properties"] == {"h": {"type": "string"}}
    assert "required" not in schema


@pytest.mark.parametrize(
    "values",
    [
        [None, 1.0],  # nullable: Foxglove has no null type
        [1, "x"],  # changes type
        [[], []],  # only empty arrays: no item type
        [[[1]], [[2]]],  # arrays of arrays
        [[1, "x"]],  # items of two types
        [{"x": 1}, [1]],
    ],
)
def test_fields_foxglove_cannot_declare_are_left_undeclared(values: list[Any]) -> None:
    schema = _schema(*({"v": v, "k": 1} for v in values))
    assert schema["properties"] == {"k": {"type": "integer"}}


def test_no_message_gives_an_object_of_no_declared_fields() -> None:
    assert SchemaBuilder().schema("t") == {"title": "t", "type": "object", "properties": {}}
