"""JSON Schemas inferred from the messages of a channel, in the subset Foxglove reads.

A decoded channel of a recording carries many message kinds (J2735 JSON, CAN frames, the
rig's own JSON) whose fields are optional, nullable or choices. Rather than a hand-written
schema per kind, which would drift from the messages, `SchemaBuilder` observes every message
of a channel before it is written and declares each field with the one type it has wherever it
occurs, so every message of the channel is valid against the schema by construction.

Foxglove and Lichtblick turn a schema into their datatypes with a small parser: every property
needs a single `type` (boolean, string, number, integer, object with `properties`, array with
typed `items`), and `null`, type lists, `anyOf` and arrays of arrays are refused. A field that
is null somewhere, changes type, or is only ever an empty array is therefore left undeclared
(JSON Schema allows undeclared properties); the message still carries it.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

_CONFLICT = "conflict"
"""A field seen with two types, or with a type Foxglove cannot declare: left undeclared."""


def _shape(value: Any) -> dict[str, Any]:
    """The schema shape of one JSON value (internal form: `items` None = no item seen)."""
    if isinstance(value, bool):
        return {"type": "boolean"}
    if isinstance(value, int):
        return {"type": "integer"}
    if isinstance(value, float):
        return {"type": "number"}
    if isinstance(value, str):
        return {"type": "string"}
    if isinstance(value, Mapping):
        return {"type": "object", "properties": {k: _shape(v) for k, v in value.items()}}
    if isinstance(value, list | tuple):
        items: dict[str, Any] | None = None
        for item in value:
            items = _merge(items, _shape(item))
        return {"type": "array", "items": items}
    return {"type": _CONFLICT}  # null (or anything JSON has no type for)


def _merge(a: dict[str, Any] | None, b: dict[str, Any]) -> dict[str, Any]:
    if a is None:
        return b
    kinds = {a["type"], b["type"]}
    if kinds == {"integer", "number"}:
        return {"type": "number"}
    if len(kinds) > 1 or _CONFLICT in kinds:
        return {"type": _CONFLICT}
    if a["type"] == "object":
        props = dict(a["properties"])
        for name, shape in b["properties"].items():
            props[name] = _merge(props.get(name), shape)
        return {"type": "object", "properties": props}
    if a["type"] == "array":
        items = a["items"] if b["items"] is None else _merge(a["items"], b["items"])
        return {"type": "array", "items": items}
    return a


def _declared(shape: dict[str, Any] | None) -> dict[str, Any] | None:
    """The schema of a shape as Foxglove reads it, or None where it cannot be declared."""
    if shape is None or shape["type"] == _CONFLICT:
        return None
    if shape["type"] == "object":
        props = {}
        for name, sub in shape["properties"].items():
            declared = _declared(sub)
            if declared is not None:
                props[name] = declared
        return {"type": "object", "properties": props}
    if shape["type"] == "array":
        items = _declared(shape["items"])
        if items is None or items["type"] == "array":
            return None
        return {"type": "array", "items": items}
    return dict(shape)


class SchemaBuilder:
    """Observes the messages (JSON objects) of one channel; `schema` declares their fields."""

    def __init__(self) -> None:
        self._shape: dict[str, Any] | None = None

    def observe(self, message: Mapping[str, Any]) -> bool:
        """Take one message in; whether the shape changed (the schema may have: a live view
        advertises its channel anew then)."""
        shape = _merge(self._shape, _shape(message))
        changed = shape != self._shape
        self._shape = shape
        return changed

    def schema(self, title: str, description: str = "") -> dict[str, Any]:
        """The JSON Schema (an object) every observed message is valid against."""
        root = _declared(self._shape) or {"type": "object", "properties": {}}
        head: dict[str, Any] = {"title": title}
        if description:
            head["description"] = description
        return {**head, **root}
