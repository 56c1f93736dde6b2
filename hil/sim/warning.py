"""The rig's one view of a warning it received: what the driver, the metrics, `warnings.csv`
and the fault outcomes read of a warner's `WarningMessage`, with its envelope's times.

The rig's inbox builds it once per sample (`ReceivedWarning.from_message`); MIL builds it from
the decision its in-process core made (`from_output`), which was created and arrived when it
was decided.
"""

from __future__ import annotations

from dataclasses import dataclass

from rlrws.bus.envelope import Envelope
from rlrws.common.params import ColorBands
from rlrws.common.types import WarningOutput, WarningStatus
from rlrws.messages.warning import WarningMessage

SOLVED_STATUSES = frozenset({WarningStatus.OK, WarningStatus.FALLBACK})
"""The statuses of a decision for which the solver ran (its compute time is a cycle time)."""
_RED_ABOVE = ColorBands().red_above


@dataclass(frozen=True, slots=True)
class ReceivedWarning:
    """One warning as the rig received it: its value u, colour and circle diameter (the
    warner's own, `rlrws.common.display.warning_cue`), advice, status and why (`reason`), who
    made it, whether u is graded (a braking request) or a step (warn or not), the SPaT it used
    and its compute time, and its times on the run's clock."""

    t_s: float
    value: float
    color: str
    diameter: float
    status: WarningStatus
    advised_accel_mps2: float
    algorithm: str
    graded: bool
    spat_stamp_s: float | None
    solve_ms: float
    created_s: float
    """When it was created (the envelope's `created_s`; MIL: its decision time)."""
    arrived_s: float
    """When it reached the rig (the envelope's arrival, else its delivery time; MIL: its
    decision time): a stalled warner's come late."""
    reason: str = ""
    """Why it has its value (the message's `reason`; "" where the warner gave none)."""

    @classmethod
    def from_message(cls, m: WarningMessage, meta: Envelope) -> ReceivedWarning:
        """A warning from the bus, with its envelope's times."""
        arrived_s = meta.arrived_s if meta.arrived_s is not None else meta.deliver_at_s
        return cls(
            **_shared(m),
            graded=m.graded,
            created_s=meta.created_s,
            arrived_s=arrived_s,
            reason=m.reason,
        )

    @classmethod
    def from_output(cls, w: WarningOutput, graded: bool, reason: str) -> ReceivedWarning:
        """A decision made in-process, with the core's `reason`: created, and there, when it
        was decided."""
        return cls(**_shared(w), graded=graded, created_s=w.t_s, arrived_s=w.t_s, reason=reason)

    @property
    def is_red(self) -> bool:
        return self.value > _RED_ABOVE

    @property
    def solved(self) -> bool:
        """The solver ran for this decision (its compute time is a cycle time)."""
        return self.status in SOLVED_STATUSES


_SHARED = (
    "t_s",
    "value",
    "color",
    "diameter",
    "status",
    "advised_accel_mps2",
    "algorithm",
    "spat_stamp_s",
    "solve_ms",
)
"""The fields a received warning takes as they are from a `WarningOutput` or the
`WarningMessage` made of one (the message derives its fields from the output's)."""


def _shared(source: WarningOutput | WarningMessage) -> dict[str, object]:
    return {name: getattr(source, name) for name in _SHARED}
