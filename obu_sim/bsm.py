"""Vehicle truth -> J2735 BSM: the ego's own GNSS fix and the BSMs of connected vehicles.

Each vehicle keeps a stable TemporaryID (a hash of its id) and its own MsgCount, as a real
OBU does for the length of a trip; DSecond is the send time in UTC from the clock.
"""

from __future__ import annotations

import hashlib
from collections.abc import Callable
from datetime import datetime
from functools import lru_cache

from obu_sim.state import GnssFix
from rlrws.j2735 import Bsm, BsmCore, TransmissionState
from rlrws.j2735.timefields import dsecond
from rlrws.messages.truth import VehicleTruth

MSG_COUNT_MODULO = 128


@lru_cache(maxsize=1024)  # every BSM of a vehicle carries its id: hashed once a vehicle
def temp_id(vehicle_id: str) -> bytes:
    """A stable 4-byte TemporaryID for a vehicle id."""
    return hashlib.blake2s(vehicle_id.encode(), digest_size=4).digest()


class BsmBuilder:
    """Builds the BSM of any vehicle from its truth and its (noisy) fix.

    `position_sigma_m` goes in the BSM's positional accuracy (semi-major axis).
    """

    def __init__(self, utc_at: Callable[[float], datetime], position_sigma_m: float) -> None:
        self._utc_at = utc_at
        self._sigma_m = position_sigma_m
        self._counts: dict[str, int] = {}

    def build(
        self, vehicle: VehicleTruth, fix: GnssFix, now_s: float, clock_offset_s: float = 0.0
    ) -> Bsm:
        """`clock_offset_s`: how far the sender's clock is ahead of `now_s` (a clock fault)."""
        count = self._counts.get(vehicle.id, 0)
        self._counts[vehicle.id] = (count + 1) % MSG_COUNT_MODULO
        dsecond_ms = dsecond(self._utc_at(now_s + clock_offset_s))
        return Bsm(
            core=BsmCore(
                msg_count=count,
                temp_id=temp_id(vehicle.id),
                dsecond_ms=dsecond_ms,
                lat_deg=fix.lat_deg,
                lon_deg=fix.lon_deg,
                speed_mps=fix.speed_mps,
                heading_deg=fix.heading_deg % 360.0,
                accel_long_mps2=vehicle.accel_mps2,
                transmission=TransmissionState.FORWARD_GEARS,
                semi_major_m=self._sigma_m,
                semi_minor_m=self._sigma_m,
                semi_major_orientation_deg=0.0,
                length_m=vehicle.length_m,
            )
        )
