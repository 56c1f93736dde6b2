"""The ground truth the rig publishes each step: `P/truth/signal` (the controller, for the RSU)
and `P/truth/vehicles` (every vehicle, for the OBU).

The rig builds these from SUMO without re-validating (`model_construct`: it is the source of
the values, and it builds them every 0.1 s); the simulators parse every sample with them, so a
malformed truth is rejected naming the bad field and is never half-used. Positions are front
bumpers; times are scenario seconds.
"""

from __future__ import annotations

from pydantic import Field, model_validator

from rlrws.common.types import Phase
from rlrws.messages.base import Message


class PhaseInterval(Message):
    """An upcoming phase of a signal group in the controller's plan."""

    state: Phase
    start_s: float
    end_s: float


class SignalGroupTruth(Message):
    """One signal group now: its state, when that state ends (a fixed-time plan: all three
    end times equal), and the plan after it."""

    state: Phase
    min_end_s: float
    max_end_s: float
    likely_end_s: float
    next: tuple[PhaseInterval, ...] = ()

    @model_validator(mode="after")
    def _ordered(self) -> SignalGroupTruth:
        if not self.min_end_s <= self.likely_end_s <= self.max_end_s:
            raise ValueError(
                f"end times out of order: min {self.min_end_s}, likely {self.likely_end_s},"
                f" max {self.max_end_s}"
            )
        return self


class SignalTruth(Message):
    """One `P/truth/signal` sample; `signal_groups` is keyed by the group number."""

    t_s: float
    utc: str
    tls_id: str
    phase_index: int
    ego_signal_group: int
    signal_groups: dict[int, SignalGroupTruth] = Field(min_length=1)


class VehicleTruth(Message):
    """One vehicle at one step. `x_m` is along the ego's approach (the warner's frame: metres
    from the ego's stop bar, negative before it), None off that route."""

    id: str = Field(min_length=1)
    role: str
    connected: bool
    lat_deg: float = Field(ge=-90, le=90)
    lon_deg: float = Field(ge=-180, le=180)
    heading_deg: float = Field(ge=0, le=360, description="clockwise from north")
    speed_mps: float = Field(ge=0)
    accel_mps2: float
    lane_id: str
    lane_pos_m: float
    x_m: float | None
    length_m: float = Field(gt=0)


class LeadTruth(Message):
    """The nearest vehicle ahead of the ego in its lane: bumper-to-bumper gap."""

    id: str
    gap_m: float
    speed_mps: float = Field(ge=0)


class CollisionTruth(Message):
    """A collision SUMO reported in the step."""

    collider: str
    victim: str
    kind: str


class VehiclesTruth(Message):
    """One `P/truth/vehicles` sample: every vehicle in the world, the ego among them."""

    t_s: float
    utc: str
    ego_id: str
    ego: VehicleTruth | None
    lead: LeadTruth | None
    vehicles: tuple[VehicleTruth, ...]
    collisions: tuple[CollisionTruth, ...] = ()
