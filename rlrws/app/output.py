"""The warner's two outputs: the cluster CAN frame and (`rlrws.messages.warning`) the JSON
sample on `P/warner/warning`.

Both come from one WarningOutput so the display on the key and the display on CAN can never
disagree. A warning the shell could not compute (stale or missing inputs) is built here too,
with no colour, so nothing downstream can mistake it for a green.
"""

from __future__ import annotations

from rlrws.common.display import NO_COLOR
from rlrws.common.types import WarningOutput, WarningStatus
from rlrws.messages.can_frames import ClusterWarning

DBC_COLORS = frozenset({"green", "yellow", "red", NO_COLOR})


def no_advice(
    t_s: float, status: WarningStatus, algorithm: str, spat_stamp_s: float | None
) -> WarningOutput:
    """A warning cycle without a computed value: flagged by its status, never coloured."""
    return WarningOutput(
        t_s=t_s,
        value=0.0,
        color=NO_COLOR,
        diameter=0.0,
        advised_accel_mps2=0.0,
        status=status,
        algorithm=algorithm,
        solver="none",
        solver_status="not_run",
        solve_ms=0.0,
        spat_stamp_s=spat_stamp_s,
    )


def cluster_frame(out: WarningOutput) -> ClusterWarning:
    """The DBC view of a warning; a colour the DBC does not know is shown as none."""
    return ClusterWarning(
        value=out.value,
        advised_accel_mps2=out.advised_accel_mps2,
        diameter=out.diameter,
        color=out.color if out.color in DBC_COLORS else NO_COLOR,
        status=out.status,
        algorithm=out.algorithm,
    )
