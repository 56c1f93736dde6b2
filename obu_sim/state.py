"""What the OBU knows from the latest vehicle truth, and what it decides to emit.

Pure (no bus, no clock): the process feeds it truth and asks it for the ego's CAN signals,
the radar's lead target, whether the RSU is in radio range and which vehicles are connected.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from rlrws.messages.can_frames import RadarLead, VehicleDynamics
from rlrws.messages.truth import VehiclesTruth, VehicleTruth

EARTH_RADIUS_M = 6_371_008.8
BRAKE_DECEL_MPS2 = 0.5


def ground_distance_m(lat1_deg: float, lon1_deg: float, lat2_deg: float, lon2_deg: float) -> float:
    """Great-circle (haversine) distance; radio range is a ground distance, not a lane one."""
    p1, p2 = math.radians(lat1_deg), math.radians(lat2_deg)
    dp, dl = p2 - p1, math.radians(lon2_deg - lon1_deg)
    h = math.sin(dp / 2) ** 2 + math.cos(p1) * math.cos(p2) * math.sin(dl / 2) ** 2
    return 2 * EARTH_RADIUS_M * math.asin(min(1.0, math.sqrt(h)))


@dataclass(frozen=True, slots=True)
class GnssFix:
    """The ego's position as its GNSS receiver reports it (truth plus receiver noise)."""

    lat_deg: float
    lon_deg: float
    heading_deg: float
    speed_mps: float


class GnssNoise:
    """Gaussian horizontal position noise, sigma per axis in metres (the paper's OBU: 0.1 m).

    The draws are made `DRAWS_AHEAD` at a time: a generator's draws of n values are its draws
    of one value n times, in order, so each fix gets the very (east, north) pair one call per
    fix would, without a NumPy call per fix."""

    DRAWS_AHEAD = 512

    def __init__(self, sigma_m: float, seed: int) -> None:
        self._sigma_m = sigma_m
        self._rng = np.random.default_rng(seed)
        self._drawn: list[float] = []
        self._next = 0

    def _pair(self) -> tuple[float, float]:
        if self._next + 2 > len(self._drawn):
            self._drawn = self._rng.normal(0.0, self._sigma_m, size=self.DRAWS_AHEAD).tolist()
            self._next = 0
        i = self._next
        self._next = i + 2
        return self._drawn[i], self._drawn[i + 1]

    def fix(self, v: VehicleTruth) -> GnssFix:
        east_m, north_m = self._pair()
        dlat = math.degrees(north_m / EARTH_RADIUS_M)
        dlon = math.degrees(east_m / (EARTH_RADIUS_M * math.cos(math.radians(v.lat_deg))))
        return GnssFix(
            lat_deg=v.lat_deg + dlat,
            lon_deg=v.lon_deg + dlon,
            heading_deg=v.heading_deg,
            speed_mps=v.speed_mps,
        )


class ObuState:
    """The ego's view of the latest truth: its own state, its radar lead, the RSU's range."""

    def __init__(
        self,
        ego_id: str,
        rsu_lat_deg: float,
        rsu_lon_deg: float,
        relay_range_m: float,
        radar_range_m: float,
        v2v_range_m: float = math.inf,
    ) -> None:
        self._ego_id = ego_id
        self._rsu = (rsu_lat_deg, rsu_lon_deg)
        self._relay_range_m = relay_range_m
        self._radar_range_m = radar_range_m
        self._v2v_range_m = v2v_range_m
        self._truth: VehiclesTruth | None = None
        self._ego: VehicleTruth | None = None
        self._dynamics: VehicleDynamics | None = None

    def update(self, truth: VehiclesTruth) -> bool:
        """Take a new truth sample; False if the ego is not in it (then nothing is emitted)."""
        self._truth = truth
        self._ego = next((v for v in truth.vehicles if v.id == self._ego_id), None)
        self._dynamics = None
        return self._ego is not None

    @property
    def ego(self) -> VehicleTruth | None:
        return self._ego

    def rsu_distance_m(self) -> float | None:
        if self._ego is None:
            return None
        return ground_distance_m(self._ego.lat_deg, self._ego.lon_deg, *self._rsu)

    def in_rsu_range(self) -> bool:
        """True while the ego is within radio range of the RSU: only then are V2X relayed."""
        d = self.rsu_distance_m()
        return d is not None and d <= self._relay_range_m

    def dynamics(self) -> VehicleDynamics | None:
        """The ego's CAN signals; the brake pedal is read as pressed on any deceleration
        beyond BRAKE_DECEL_MPS2 (the truth carries no pedal)."""
        if self._ego is None:
            return None
        if self._dynamics is None:  # CAN runs at 50 Hz, the truth at 10: built once a truth
            self._dynamics = VehicleDynamics(
                speed_mps=self._ego.speed_mps,
                accel_mps2=self._ego.accel_mps2,
                brake_pressed=self._ego.accel_mps2 <= -BRAKE_DECEL_MPS2,
            )
        return self._dynamics

    def radar_lead(self) -> RadarLead | None:
        """The truth's lead of this ego (SUMO's leader in its lane) if within radar range."""
        ego, truth = self._ego, self._truth
        if ego is None or truth is None or truth.ego_id != self._ego_id or truth.lead is None:
            return None
        lead = truth.lead
        if not 0.0 <= lead.gap_m <= self._radar_range_m:
            return None
        return RadarLead(
            range_m=lead.gap_m, range_rate_mps=lead.speed_mps - ego.speed_mps, valid=True
        )

    def connected_vehicles(self) -> tuple[VehicleTruth, ...]:
        """Other vehicles that broadcast BSMs and are within V2V radio range of the ego (the
        ego's own BSM is its GNSS output)."""
        ego = self._ego
        if self._truth is None or ego is None:
            return ()
        others = (v for v in self._truth.vehicles if v.id != self._ego_id and v.connected)
        return tuple(
            v
            for v in others
            if ground_distance_m(ego.lat_deg, ego.lon_deg, v.lat_deg, v.lon_deg)
            <= self._v2v_range_m
        )
