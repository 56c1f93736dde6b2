"""The warning's CAN view, and a no-advice warning is never coloured."""

from __future__ import annotations

from dataclasses import replace

from rlrws.app.output import cluster_frame, no_advice
from rlrws.bus.dbc import decode, encode
from rlrws.common.display import NO_COLOR
from rlrws.common.types import WarningStatus


def test_no_advice_is_uncoloured_and_keeps_its_status() -> None:
    out = no_advice(5.0, WarningStatus.DEGRADED, "rlrws", spat_stamp_s=3.2)
    assert out.color == NO_COLOR and out.diameter == 0.0
    frame = decode(encode(cluster_frame(out)))
    assert frame is not None and frame.status is WarningStatus.DEGRADED
    assert frame.color == NO_COLOR


def test_unknown_colour_goes_on_can_as_none() -> None:
    out = no_advice(0.0, WarningStatus.OK, "rlrws", None)
    assert cluster_frame(replace(out, color="magenta")).color == NO_COLOR
