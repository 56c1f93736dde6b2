"""Synthetic warning messages as a warner publishes them (`rlrws.messages.warning.WarningMessage`):
every field a test does not name has a neutral value."""

from __future__ import annotations

from typing import Any

from rlrws.messages.warning import WarningMessage

NEUTRAL: dict[str, Any] = {
    "t_s": 0.0,
    "value": 0.0,
    "color": "yellow",
    "diameter": 0.5,
    "advised_accel_mps2": -1.0,
    "status": "ok",
    "algorithm": "a",
    "solver": "s",
    "solver_status": "x",
    "solve_ms": 0.0,
}
"""The fields a test does not name: a yellow, valid warning of value 0 at t = 0."""


def warning_message(**fields: Any) -> WarningMessage:
    """A warning message with `fields` and `NEUTRAL` for the rest."""
    return WarningMessage(**{**NEUTRAL, **fields})
