"""Observation types fed to the warner core.

Positions are along the ego's approach lane, in metres relative to the stop bar of the
ego's signal group: negative before the bar, 0 at the bar (the paper's convention).
Times are seconds on the warner's clock (simulated seconds since t = 0 in the rig, Unix
seconds in a vehicle); converting J2735 time fields into that clock happens in the I/O shell.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import StrEnum
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # only the prediction's arrays are NumPy: rsu-sim starts without it
    from collections.abc import Sequence

    import numpy as np

X_TL_M = 0.0
"""The stop bar's position x_TL (the paper's): the origin of every along-lane position."""


class Phase(StrEnum):
    """Signal phase of one movement, reduced to what the warner reasons about."""

    RED = "R"
    YELLOW = "Y"
    GREEN = "G"
    UNKNOWN = "?"


@dataclass(frozen=True, slots=True)
class PhaseEvent:
    """One SPaT MovementEvent: a phase and its end times (absolute, warner clock seconds).

    Any end time may be None (the SPaT did not carry it, or said 'unknown'). `likely_end_s`
    is the SPaT's likelyTime where the shell trusts it (`rlrws.j2735.timing`: a confidence
    below the warner's setting drops it).
    """

    phase: Phase
    min_end_s: float | None = None
    max_end_s: float | None = None
    likely_end_s: float | None = None

    def end_s(self) -> float | None:
        """When the phase is taken to end: its likely time, else the safe side of its bounds.

        A green or yellow may end at its earliest end (min, else max): taking it then never
        shows a go phase that may be over. A red may last to its latest end (max): without
        one its end is unknown (None, a red that lasts), even where a minEndTime is given, as
        deployments send a red of unknown end (minEndTime at the SPaT's own time stamp, no
        maxEndTime, J2735 TimeChangeDetails). An unknown phase: as a go phase (it is never
        advised on: `rlrws.core.gate` flags it).
        """
        if self.phase is Phase.RED:
            order: tuple[float | None, ...] = (self.likely_end_s, self.max_end_s)
        else:
            order = (self.likely_end_s, self.min_end_s, self.max_end_s)
        for t in order:
            if t is not None and math.isfinite(t):
                return t
        return None

    def carries_time(self) -> bool:
        """Whether the SPaT gave this phase any end time at all (J2735: a MovementEvent's
        `timing` is optional; minEndTime is mandatory within it)."""
        return any(t is not None for t in (self.min_end_s, self.max_end_s, self.likely_end_s))


@dataclass(frozen=True, slots=True)
class SignalTiming:
    """SPaT timing of the ego's signal group: the current event and any upcoming ones.

    `stamp_s` is the creation time of the SPaT it came from (for the age of the data).
    `no_green` says why no green may be shown from this timing (preemption or priority
    active: the controller may cut any phase short), None: a green may be shown. `caveat`
    says what the shell made conservative about it (an arrival lag taken off a permissive
    phase and added to a red), for the warning's reason; None: the timing is as sent.
    """

    stamp_s: float
    events: tuple[PhaseEvent, ...]
    no_green: str | None = None
    caveat: str | None = None

    def phase_at(self, t_s: float) -> Phase:
        """Phase expected at time t_s from the event list; UNKNOWN past the known end."""
        return self.phases_at((t_s,))[0]

    def phases_at(self, times_s: Sequence[float]) -> list[Phase]:
        """`phase_at` of each time, each event's end taken once (a prediction asks for every
        step of its horizon, a hundred times a second)."""
        ends = [(ev.end_s(), ev.phase) for ev in self.events]
        phases: list[Phase] = []
        for t_s in times_s:
            for end, phase in ends:
                if end is None or t_s < end:
                    phases.append(phase)
                    break
            else:
                phases.append(Phase.UNKNOWN)
        return phases


@dataclass(frozen=True, slots=True)
class VehicleState:
    """Longitudinal state of one vehicle at `stamp_s` (the measurement's time)."""

    stamp_s: float
    x_m: float
    v_mps: float
    a_mps2: float = 0.0

    def is_finite(self) -> bool:
        return all(math.isfinite(f) for f in (self.stamp_s, self.x_m, self.v_mps, self.a_mps2))


@dataclass(frozen=True, slots=True)
class TrafficPrediction:
    """Output of the traffic prediction: the 10 s look-ahead the MPC plans against.

    Arrays are sampled at t0_s + k * dt_s, k = 0..n (so `ego_x_m[0]` is the estimate now).
    Lead arrays are None when there is no immediate preceding vehicle.
    """

    t0_s: float
    dt_s: float
    ego_x_m: np.ndarray
    ego_v_mps: np.ndarray
    lead_x_m: np.ndarray | None
    lead_v_mps: np.ndarray | None
    lead_x_std_m: np.ndarray | None
    cell_edges_m: np.ndarray
    density_veh_per_m: np.ndarray
    speed_mps: np.ndarray

    def times_s(self) -> np.ndarray:
        import numpy as np

        return self.t0_s + self.dt_s * np.arange(self.ego_x_m.shape[0])


@dataclass(frozen=True, slots=True)
class FilterEstimate:
    """What the traffic filter believes at `t_s`: its state over the window's cells and the
    state's covariance, and the innovation of its last update (what its measurements said
    against what it expected).

    State x = [density of each cell (veh/m), then speed of each cell (m/s)], cell j covering
    [first_edge_m + j cell_m, first_edge_m + (j + 1) cell_m); `covariance` is that state's
    (2 N x 2 N). `innovation` (measured minus expected speeds, m/s) and
    `innovation_covariance` (its predicted covariance S) are of the update at
    `innovation_t_s`; None when the filter has not been updated with a measurement since it
    last started.
    """

    t_s: float
    first_edge_m: float
    cell_m: float
    density_veh_per_m: np.ndarray
    speed_mps: np.ndarray
    covariance: np.ndarray
    innovation_t_s: float | None = None
    innovation: np.ndarray | None = None
    innovation_covariance: np.ndarray | None = None


class WarningStatus(StrEnum):
    """Why the warning has the value it has. Anything but OK is flagged to the display."""

    OK = "ok"  # a solved plan
    NO_SPAT = "no_spat"  # no usable signal timing: no advice, never a silent green
    DEGRADED = "degraded"  # inputs stale (set by the process shell)
    FALLBACK = "fallback"  # the solver failed; the value comes from the fallback plan
    INVALID_INPUT = "invalid_input"  # NaN or impossible ego state
    PASSED = "passed"  # the ego is past the stop bar: nothing to warn about


@dataclass(frozen=True, slots=True)
class WarningOutput:
    """What the warner shows and publishes each warning cycle.

    `value` is u in [-20, 100]; `color` and `diameter` come from `rlrws.common.display`.
    `spat_stamp_s` is the creation time of the SPaT the decision used (for its age).
    """

    t_s: float
    value: float
    color: str
    diameter: float
    advised_accel_mps2: float
    status: WarningStatus
    algorithm: str
    solver: str
    solver_status: str
    solve_ms: float
    spat_stamp_s: float | None
    plan_t_s: tuple[float, ...] = ()
    plan_u: tuple[float, ...] = ()
    plan_x_m: tuple[float, ...] = ()
    plan_v_mps: tuple[float, ...] = ()
