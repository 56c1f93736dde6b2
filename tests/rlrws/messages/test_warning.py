"""The warning sample: the warner's JSON of a cycle parses back to the same values, and a
malformed sample is rejected naming the field."""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import replace
from typing import Any

import pytest
from pydantic import ValidationError

from rlrws.app.output import no_advice
from rlrws.common.types import WarningStatus
from rlrws.messages.warning import WarningMessage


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
    msg = WarningMessage.model_validate_json(payload)
    assert msg.value == 42.5 and msg.status is WarningStatus.DEGRADED
    assert msg.spat_stamp_s == 4.9 and msg.solver == "none" and msg.plan_u == (1.0, None)
    assert not msg.graded
    body = json.loads(payload)
    del body["graded"]
    assert WarningMessage.model_validate(body).graded  # a warner that does not say is graded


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
    with pytest.raises(ValidationError, match=field):
        WarningMessage.model_validate(body)
