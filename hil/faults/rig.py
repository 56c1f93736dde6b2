"""Faults the rig applies itself: to the processes of a run and to their clocks.

A rig kind's `build(spec, params, context)` returns an object the rig calls as the run goes
(see `docs/faults.md`, "adding a kind").
"""

from __future__ import annotations

from rlrws.messages.faults import FaultKinds

RIG_KINDS = FaultKinds()
"""Every rig kind."""
