"""The ground truth the rig publishes each step: `P/truth/signal` (the controller, for the RSU)
and `P/truth/vehicles` (every vehicle, for the OBU).

The rig builds these from SUMO with the constructors (it is the source of the values, and it
builds them every 0.1 s: only the end times' order is checked there); the simulators parse
every sample with them (`from_json`, every constraint checked), so a malformed truth is
rejected naming the message and the bad field and is never half-used. Positions are front
bumpers; times are scenario seconds.
"""

from __future__ import annotations

from typing import Annotated

import msgspec

from rlrws.common.types import Phase
from rlrws.messages.base import MAX_FLOAT, BusMessage, Finite, NonNegative


class PhaseInterval(BusMessage, frozen=True, kw_only=True):
    """An upcoming phase of a signal group in the controller's plan."""

    state: Phase
    start_s: Finite
    end_s: Finite


class SignalGroupTruth(BusMessage, frozen=True, kw_only=True):
    """One signal group now: its state, when that state ends (a fixed-time plan: all three
    end times equal), and the plan after it."""

    state: Phase
    min_end_s: Finite
    max_end_s: Finite
    likely_end_s: Finite
    next: tuple[PhaseInterval, ...] = ()

    def __post_init__(self) -> None:
        if not self.min_end_s <= self.likely_end_s <= self.max_end_s:
            raise ValueError(
                f"end times out of order: min {self.min_end_s}, likely {self.likely_end_s},"
                f" max {self.max_end_s}"
            )


class SignalTruth(BusMessage, frozen=True, kw_only=True):
    """One `P/truth/signal` sample; `signal_groups` is keyed by the group number."""

    t_s: Finite
    utc: str
    tls_id: str
    phase_index: int
    ego_signal_group: int
    signal_groups: Annotated[dict[int, SignalGroupTruth], msgspec.Meta(min_length=1)]


class VehicleTruth(BusMessage, frozen=True, kw_only=True):
    """One vehicle at one step. `x_m` is along the ego's approach (the warner's frame: metres
    from the ego's stop bar, negative before it), None off that route."""

    id: Annotated[str, msgspec.Meta(min_length=1)]
    role: str
    connected: bool
    lat_deg: Annotated[float, msgspec.Meta(ge=-90, le=90)]
    lon_deg: Annotated[float, msgspec.Meta(ge=-180, le=180)]
    heading_deg: Annotated[float, msgspec.Meta(ge=0, le=360, description="clockwise from north")]
    speed_mps: NonNegative
    accel_mps2: Finite
    lane_id: str
    lane_pos_m: Finite
    x_m: Finite | None
    length_m: Annotated[float, msgspec.Meta(gt=0, le=MAX_FLOAT)]


class LeadTruth(BusMessage, frozen=True, kw_only=True):
    """The nearest vehicle ahead of the ego in its lane: bumper-to-bumper gap."""

    id: str
    gap_m: Finite
    speed_mps: NonNegative


class CollisionTruth(BusMessage, frozen=True, kw_only=True):
    """A collision SUMO reported in the step."""

    collider: str
    victim: str
    kind: str


class VehiclesTruth(BusMessage, frozen=True, kw_only=True):
    """One `P/truth/vehicles` sample: every vehicle in the world, the ego among them."""

    t_s: Finite
    utc: str
    ego_id: str
    ego: VehicleTruth | None
    lead: LeadTruth | None
    vehicles: tuple[VehicleTruth, ...]
    collisions: tuple[CollisionTruth, ...] = ()
