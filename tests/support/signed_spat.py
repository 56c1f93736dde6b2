"""The SPaT and the instant the verifier's tests sign and check it at."""

from __future__ import annotations

from datetime import UTC, datetime

from rlrws.j2735 import Spat, encode_frame
from rlrws.j2735.messages import (
    IntersectionState,
    MovementEvent,
    MovementPhaseState,
    MovementState,
)

T0 = datetime(2026, 6, 1, 12, tzinfo=UTC)
"""When the test PKI's certificates are valid and the messages are signed."""

SPAT = encode_frame(
    Spat(
        intersections=[
            IntersectionState(
                id=7,
                revision=1,
                states=[
                    MovementState(
                        signal_group=2,
                        events=[MovementEvent(phase=MovementPhaseState.STOP_AND_REMAIN)],
                    )
                ],
            )
        ]
    )
)
"""One red SPaT's MessageFrame: what the tests sign."""
