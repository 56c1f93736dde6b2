"""The warner shell's inputs as tests build them: J2735 frames of a small intersection south of
REF (MAP, SPaT, BSM), the UTC clock of the tests, a shell with a recording core."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from datetime import UTC, datetime, timedelta

from rlrws.app.freshness import StalenessSettings
from rlrws.app.plausibility import PlausibilitySettings
from rlrws.app.shell import WarnerShell
from rlrws.bus import dbc
from rlrws.common.types import SignalTiming, VehicleState, WarningOutput, WarningStatus
from rlrws.j2735 import (
    Bsm,
    BsmCore,
    IntersectionState,
    IntersectionStatus,
    MovementEvent,
    MovementPhaseState,
    MovementState,
    Spat,
    encode_frame,
)
from rlrws.j2735.geometry import LaneSpec, build_intersection_map
from rlrws.j2735.timefields import moy_and_dsecond, time_mark
from rlrws.messages.can_frames import RadarLead, VehicleDynamics
from rlrws.proposed.warner import ProposedDiagnostics

T0 = datetime(2026, 6, 1, 11, 59, 55, tzinfo=UTC)  # the UTC hour rolls over at t = 5 s
REF = (44.7474, -93.3988)
M_PER_DEG_LAT = 111_132.0
INTERSECTION = 1821


def utc_at(t_s: float) -> datetime:
    return T0 + timedelta(seconds=t_s)


def to_clock_s(utc: datetime) -> float:
    return (utc - T0).total_seconds()


def lat_south(m: float) -> float:
    return REF[0] - m / M_PER_DEG_LAT


@dataclass
class RecordingCore:
    """Stands in for the core: records what the shell observed, answers a fixed warning."""

    egos: list[VehicleState] = field(default_factory=list)
    leads: list[VehicleState | None] = field(default_factory=list)
    connected: list[tuple[VehicleState, ...]] = field(default_factory=list)
    signals: list[SignalTiming | None] = field(default_factory=list)
    predicted: list[float] = field(default_factory=list)
    warned: list[float] = field(default_factory=list)
    diagnostics: ProposedDiagnostics = ProposedDiagnostics("fixed", None, None)

    def observe_signal(self, timing: SignalTiming | None) -> None:
        self.signals.append(timing)

    def observe_ego(self, ego: VehicleState) -> None:
        self.egos.append(ego)

    def observe_lead(self, lead: VehicleState | None) -> None:
        self.leads.append(lead)

    def observe_connected(self, vehicles: tuple[VehicleState, ...]) -> None:
        self.connected.append(vehicles)

    def predict(self, now_s: float) -> None:
        self.predicted.append(now_s)

    def warn(self, now_s: float) -> WarningOutput:
        self.warned.append(now_s)
        return WarningOutput(
            t_s=now_s,
            value=30.0,
            color="yellow",
            diameter=0.6,
            advised_accel_mps2=-1.5,
            status=WarningStatus.OK,
            algorithm="rlrws",
            solver="qp",
            solver_status="solved",
            solve_ms=3.0,
            spat_stamp_s=None,
        )


def lon_east(m: float) -> float:
    return REF[1] + m / (M_PER_DEG_LAT * math.cos(math.radians(REF[0])))


def map_frame(
    intersection: int = INTERSECTION, east_m: float = 0.0, signal_group: int = 2
) -> bytes:
    """A northbound approach (lane 1, group 2) to the bar 10 m south of the reference; another
    intersection `east_m` away (`signal_group` 0: J2735's "not available")."""
    bar, lon = lat_south(10.0), lon_east(east_m)
    lane = LaneSpec(
        lane_id=1,
        ingress=True,
        approach_id=1,
        nodes_latlon=[(bar, lon), (lat_south(510.0), lon)],
        connects_to=[(15, signal_group)],
        lane_width_m=3.6,
    )
    out = LaneSpec(
        lane_id=15,
        ingress=False,
        approach_id=3,
        nodes_latlon=[(REF[0] + 10 / M_PER_DEG_LAT, lon), (REF[0] + 0.003, lon)],
    )
    return encode_frame(build_intersection_map(intersection, REF[0], lon, [lane, out]))


def spat_frame(
    now_s: float, red_end_s: float, with_moy: bool = True, intersection: int = INTERSECTION
) -> bytes:
    """The SPaT sent at `now_s`; without moy, as CDOT's default sender makes it."""
    moy, ms = moy_and_dsecond(utc_at(now_s))
    tm = time_mark(utc_at(red_end_s))
    event = MovementEvent(
        MovementPhaseState.STOP_AND_REMAIN, min_end=tm, max_end=tm, likely_time=tm
    )
    state = MovementState(signal_group=2, events=[event])
    minute = moy if with_moy else None
    inter = IntersectionState(
        id=intersection, revision=0, states=[state], moy=minute, timestamp_ms=ms
    )
    return encode_frame(Spat(intersections=[inter], timestamp_moy=minute))


NO_STATUS = IntersectionStatus(0)


def spat_of(
    now_s: float,
    events: list[MovementEvent],
    status: IntersectionStatus = NO_STATUS,
    stamped_s: float | None = None,
) -> bytes:
    """A SPaT of group 2 with `events` (TimeMarks of `tm_at`), sent at `now_s` and stamped
    at `stamped_s` (None: `now_s`), the intersection's status `status`."""
    moy, ms = moy_and_dsecond(utc_at(now_s if stamped_s is None else stamped_s))
    state = MovementState(signal_group=2, events=events)
    inter = IntersectionState(
        id=INTERSECTION, revision=0, states=[state], status=status, moy=moy, timestamp_ms=ms
    )
    return encode_frame(Spat(intersections=[inter], timestamp_moy=moy))


def tm_at(t_s: float) -> int:
    """The TimeMark of the instant `t_s` on the tests' clock."""
    return time_mark(utc_at(t_s))


DSECOND_UNKNOWN = 65_535


def bsm_frame(
    south_of_ref_m: float,
    speed_mps: float,
    temp_id: bytes = b"EGO!",
    heading_deg: float = 0.0,
    east_m: float = 0.0,
) -> bytes:
    core = BsmCore(
        msg_count=0,
        temp_id=temp_id,
        dsecond_ms=DSECOND_UNKNOWN,  # these fixes carry no time (their clock is not checked)
        lat_deg=lat_south(south_of_ref_m),
        lon_deg=lon_east(east_m),
        speed_mps=speed_mps,
        heading_deg=heading_deg,
        accel_long_mps2=-0.5,
    )
    return encode_frame(Bsm(core=core))


STILL_FIXES = PlausibilitySettings(gnss_frozen_m=1e6)
"""These tests repeat one fix as a snapshot of a moving ego: the frozen-receiver check, which
would refuse it, has tests of its own (test_fault_detection.py)."""


def shell(core: RecordingCore | None = None) -> WarnerShell:
    return WarnerShell(
        core or RecordingCore(),
        "rlrws",
        StalenessSettings(),
        utc_at=utc_at,
        to_clock_s=to_clock_s,
        plausibility=STILL_FIXES,
    )


def feed_all(s: WarnerShell, now_s: float) -> None:
    s.on_v2x(map_frame(), now_s)
    s.on_v2x(spat_frame(now_s, red_end_s=now_s + 8.0), now_s)
    s.on_v2x(bsm_frame(60.0, 9.0, temp_id=b"CV01"), now_s)
    s.on_gnss(bsm_frame(110.0, 12.0), now_s)
    s.on_can(dbc.encode(VehicleDynamics(11.5, -1.25, True)), now_s)
    s.on_can(dbc.encode(RadarLead(range_m=40.0, range_rate_mps=-2.0, valid=True)), now_s)
