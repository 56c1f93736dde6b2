"""The warning sample: the warner's JSON of a cycle parses back to the same values, a
malformed sample is rejected naming the field, and its fields are WarningOutput's."""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import dataclass, fields, replace
from typing import Any, get_type_hints

import msgspec
import pytest

from rlrws.app.output import no_advice
from rlrws.common.types import WarningOutput, WarningStatus
from rlrws.messages.base import BusMessage, Finite, MessageError
from rlrws.messages.warning import WarningMessage, output_fields


def _sample(graded: bool = False, **changes: object) -> bytes:
    out = replace(no_advice(5.0, WarningStatus.DEGRADED, "baseline", spat_stamp_s=None), **changes)
    return WarningMessage.from_output(
        out,
        reason="stale: spat",
        inputs_age_s={"spat": 1.5, "gnss": None},
        counters={"v2x.rejected": 2},
        diagnostics={"x_m": float("nan")},
        graded=graded,
    ).to_json_bytes()


def test_json_has_output_fields_status_inputs_and_counters() -> None:
    body = json.loads(_sample())
    assert body["status"] == "degraded" and body["algorithm"] == "baseline"
    assert body["inputs"] == {"spat": 1.5, "gnss": None}
    assert body["counters"] == {"v2x.rejected": 2}
    assert body["diagnostics"] == {"x_m": None}
    assert body["reason"] == "stale: spat" and body["t_s"] == 5.0
    assert body["graded"] is False  # the baseline's step warning says so


def test_the_sample_parses_back_to_the_output() -> None:
    payload = _sample(value=42.5, plan_u=(1.0, float("inf")), spat_stamp_s=4.9)
    msg = WarningMessage.from_json(payload)
    assert msg.value == 42.5 and msg.status is WarningStatus.DEGRADED
    assert msg.spat_stamp_s == 4.9 and msg.solver == "none" and msg.plan_u == (1.0, None)
    assert not msg.graded
    body = json.loads(payload)
    del body["graded"]
    assert WarningMessage.from_dict(body).graded  # a warner that does not say is graded


def test_the_sample_is_compact_json() -> None:
    assert _sample().startswith(b'{"t_s":5.0,"value":0.0,"color":"none",')


@pytest.mark.parametrize(
    ("edit", "field"),
    [
        (lambda b: b.pop("solve_ms"), "solve_ms"),
        (lambda b: b.update(value=None), "value"),
        (lambda b: b.update(status="fine"), "status"),
    ],
)
def test_a_malformed_sample_names_the_field(
    edit: Callable[[dict[str, Any]], object], field: str
) -> None:
    body = json.loads(_sample())
    edit(body)
    with pytest.raises(MessageError, match=field):
        WarningMessage.from_dict(body)


def test_the_message_declares_the_outputs_fields_once() -> None:
    """WarningMessage's first fields are WarningOutput's: the same names in the same order and
    the same types as the JSON carries them (a number finite, a plan's point may be null),
    then the warner's own."""
    hints = get_type_hints(WarningOutput)
    names = [f.name for f in fields(WarningOutput)]
    message = {f.name: f for f in msgspec.structs.fields(WarningMessage)}
    assert list(message)[: len(names)] == names
    assert list(message)[len(names) :] == ["graded", "reason", "inputs", "counters", "diagnostics"]
    as_json = {
        float: Finite,
        float | None: Finite | None,
        tuple[float, ...]: tuple[Finite | None, ...],
    }
    for name in names:
        assert message[name].type == as_json.get(hints[name], hints[name]), name
    assert message["value"].type == Finite and message["status"].type is WarningStatus
    assert message["spat_stamp_s"].type == Finite | None
    assert not message["spat_stamp_s"].required  # may be left out: None
    assert message["solve_ms"].required


def test_a_field_added_to_the_output_shows_up_in_the_message() -> None:
    @dataclass(frozen=True)
    class Wider(WarningOutput):
        margin_m: float = 2.0
        note: str | None = None

    wider = msgspec.defstruct("Wider", output_fields(Wider), bases=(BusMessage,), kw_only=True)
    declared = {f.name: f for f in msgspec.structs.fields(wider)}
    assert list(declared) == [f.name for f in fields(Wider)]
    assert declared["margin_m"].type == Finite and declared["margin_m"].default == 2.0
    assert declared["note"].type == str | None


def test_the_output_round_trips_through_the_message() -> None:
    out = replace(
        no_advice(5.0, WarningStatus.OK, "rlrws", spat_stamp_s=4.5),
        value=12.5,
        plan_t_s=(0.0, 0.2),
        plan_u=(1.0, 2.0),
        plan_x_m=(-50.0, -46.0),
        plan_v_mps=(20.0, 19.9),
    )
    payload = WarningMessage.from_output(out, "ok", {}, {}, {}, graded=True).to_json_bytes()
    msg = WarningMessage.from_json(payload)
    assert WarningOutput(**{f.name: getattr(msg, f.name) for f in fields(WarningOutput)}) == out
