"""The warning's JSON and CAN views agree, and a no-advice warning is never coloured."""

from __future__ import annotations

import json
from dataclasses import replace

from rlrws.app.output import NO_COLOR, cluster_frame, no_advice, warning_json
from rlrws.bus.dbc import decode, encode
from rlrws.common.types import WarningStatus


def test_no_advice_is_uncoloured_and_keeps_its_status() -> None:
    out = no_advice(5.0, WarningStatus.DEGRADED, "rlrws", spat_stamp_s=3.2)
    assert out.color == NO_COLOR and out.diameter == 0.0
    frame = decode(encode(cluster_frame(out)))
    assert frame is not None and frame.status is WarningStatus.DEGRADED
    assert frame.color == NO_COLOR


def test_json_has_output_fields_status_inputs_and_counters() -> None:
    out = no_advice(5.0, WarningStatus.DEGRADED, "baseline", spat_stamp_s=None)
    body = json.loads(
        warning_json(
            out,
            reason="stale: spat",
            inputs_age_s={"spat": 1.5, "gnss": None},
            counters={"v2x.rejected": 2},
            diagnostics={"x_m": float("nan")},
            graded=False,
        )
    )
    assert body["status"] == "degraded" and body["algorithm"] == "baseline"
    assert body["inputs"] == {"spat": 1.5, "gnss": None}
    assert body["counters"] == {"v2x.rejected": 2}
    assert body["diagnostics"] == {"x_m": None}
    assert body["reason"] == "stale: spat" and body["t_s"] == 5.0
    assert body["graded"] is False


def test_unknown_colour_goes_on_can_as_none() -> None:
    out = no_advice(0.0, WarningStatus.OK, "rlrws", None)
    assert cluster_frame(replace(out, color="magenta")).color == NO_COLOR
