"""The warner's `P/warner/warning` sample: one warning cycle, as the rig and any display read it.

The fields of `rlrws.common.types.WarningOutput` (what the warner shows), declared there only
and taken from there (`output_fields`), plus why it has that value, the age of each input, the
warner's counters and its diagnostics. The warner builds it from its WarningOutput without
re-validating; the rig parses every sample with it (`from_json`), so one that lacks a field or
carries a null where a number belongs is rejected naming the field.
"""

from __future__ import annotations

import dataclasses
from typing import Any, get_args, get_origin, get_type_hints

import msgspec

from rlrws.common.types import WarningOutput
from rlrws.messages.base import BusMessage, Finite


def output_fields(output: type) -> list[tuple[str, Any, Any]]:
    """A dataclass's fields (WarningOutput's) as the fields of a message struct
    (`msgspec.defstruct`), in their order, with their types and defaults as the JSON carries
    them: a number is finite, a number inside a tuple may be null (a plan's point that is not
    a number: JSON has no NaN), and a field that may be None but has no default may be left
    out (it is then None)."""
    hints = get_type_hints(output)
    fields: list[tuple[str, Any, Any]] = []
    for f in dataclasses.fields(output):
        annotation = _as_json(hints[f.name])
        if f.default is not dataclasses.MISSING:
            default: Any = f.default
        elif f.default_factory is not dataclasses.MISSING:
            default = msgspec.field(default_factory=f.default_factory)
        elif type(None) in get_args(annotation):
            default = None
        else:
            default = msgspec.NODEFAULT
        fields.append((f.name, annotation, default))
    return fields


def _as_json(annotation: Any) -> Any:
    """`tuple[float, ...]` as `tuple[Finite | None, ...]`, `float` as `Finite` (also in
    `float | None`); any other type as it is."""
    if get_origin(annotation) is tuple and get_args(annotation) == (float, ...):
        return tuple[Finite | None, ...]
    if annotation is float:
        return Finite
    if annotation == float | None:
        return Finite | None
    return annotation


_OutputFields: type[BusMessage] = msgspec.defstruct(
    "_OutputFields",
    output_fields(WarningOutput),
    bases=(BusMessage,),
    module=__name__,
    frozen=True,
    kw_only=True,
)
"""The message struct of WarningOutput's fields alone, the base of `WarningMessage`."""

_OUTPUT_NAMES = tuple(f.name for f in dataclasses.fields(WarningOutput))
"""WarningOutput's field names: its fields are scalars and tuples of floats, so taking them
as they are gives the message `dataclasses.asdict` would (which deep-copies each, once a
warning cycle, for nothing)."""


class WarningMessage(_OutputFields, frozen=True, kw_only=True):
    """One warning cycle: WarningOutput's fields (`t_s` to `plan_v_mps`), then the warner's.

    `graded`: the value is a graded warning (u in [-20, 100], the paper's warner), False for a
    step warning (warn or not, the baseline's); a warner that does not say is taken as graded.
    The plan's points, and a diagnostic, are null where they are not a number (the JSON
    carries no NaN: `to_json_bytes`)."""

    graded: bool = True
    reason: str = ""
    inputs: dict[str, Finite | None] = msgspec.field(default_factory=dict)
    counters: dict[str, int] = msgspec.field(default_factory=dict)
    diagnostics: dict[str, Any] = msgspec.field(default_factory=dict)

    @classmethod
    def from_output(
        cls,
        out: WarningOutput,
        reason: str,
        inputs_age_s: dict[str, float | None],
        counters: dict[str, int],
        diagnostics: dict[str, Any],
        graded: bool,
    ) -> WarningMessage:
        """The sample of one cycle of the warner (its own values: not re-validated);
        `graded` is the warner's `WarnerPlugin.graded`."""
        return cls(
            **{name: getattr(out, name) for name in _OUTPUT_NAMES},
            graded=graded,
            reason=reason,
            inputs=inputs_age_s,
            counters=counters,
            diagnostics=diagnostics,
        )
