"""The on-board unit's logic: vehicle truth in; GNSS BSM, CAN frames, relayed V2X out.

Pure (no bus): the process hands it each truth sample and asks it, on its timers, for the
frame to emit. A truth that does not parse is counted and logged; a truth that stopped
arriving (`truth_max_age_s`) or lacks the ego makes the OBU emit nothing, like a unit whose
vehicle network went quiet, so the warner sees its inputs go stale. With a signer, the
connected vehicles' BSMs go out as IEEE 1609.2 SignedData under PSID 0x20 (one certificate
stands for all of them); the ego's own fix, handed to the warner inside the vehicle, stays bare.
"""

from __future__ import annotations

import logging
from collections import Counter
from collections.abc import Callable
from datetime import datetime
from typing import TypeVar

import can

from obu_sim.bsm import BsmBuilder
from obu_sim.faults import ObuFault
from obu_sim.settings import ObuSettings
from obu_sim.state import GnssFix, GnssNoise, ObuState
from rlrws.bus import dbc
from rlrws.bus.rejects import LogLimiter, reject
from rlrws.dot2.certificates import PSID_BSM
from rlrws.dot2.secured import Signer
from rlrws.j2735 import EncodeError, encode_frame
from rlrws.messages.base import MessageError
from rlrws.messages.faults import KINDS, OBU
from rlrws.messages.truth import VehiclesTruth

log = logging.getLogger(__name__)
T = TypeVar("T")


class Obu:
    """One OBU riding in `settings.ego_id`, the RSU at (rsu_lat_deg, rsu_lon_deg)."""

    def __init__(
        self,
        settings: ObuSettings,
        rsu_lat_deg: float,
        rsu_lon_deg: float,
        utc_at: Callable[[float], datetime],
        signer: Signer | None = None,
    ) -> None:
        self._settings = settings
        self._utc_at = utc_at
        self._signer = signer
        self.state = ObuState(
            settings.ego_id,
            rsu_lat_deg,
            rsu_lon_deg,
            relay_range_m=settings.v2x_range_m,
            radar_range_m=settings.radar_range_m,
            v2v_range_m=settings.v2v_range_m,
        )
        self._noise = GnssNoise(settings.gnss_sigma_m, settings.seed)
        self._bsm = BsmBuilder(utc_at, position_sigma_m=settings.gnss_sigma_m)
        self._truth_arrived_s: float | None = None
        self.counters: Counter[str] = Counter()
        self._rejects_log = LogLimiter(log)
        self._faults: list[ObuFault] = [KINDS.build(f, at=(OBU,)) for f in settings.faults]

    def on_truth(self, payload: bytes, now_s: float) -> None:
        self.counters["truth.received"] += 1
        try:
            truth = VehiclesTruth.from_json(payload)
        except MessageError as exc:
            reject(self.counters, "truth", str(exc), self._rejects_log)
            return
        if not self.state.update(truth):
            self.counters["truth.no_ego"] += 1
        self._truth_arrived_s = now_s

    def live(self, now_s: float) -> bool:
        """The ego is in a truth no older than truth_max_age_s: only then is anything sent."""
        arrived = self._truth_arrived_s
        return (
            arrived is not None
            and now_s - arrived <= self._settings.truth_max_age_s
            and self.state.ego is not None
        )

    def _encode(self, kind: str, build: Callable[[], T]) -> T | None:
        try:
            frame = build()
        except (EncodeError, dbc.DbcError) as exc:
            self.counters[f"{kind}.encode_errors"] += 1
            log.warning("%s does not encode: %s", kind, exc)
            return None
        self.counters[f"{kind}.sent"] += 1
        return frame

    def gnss_frame(self, now_s: float) -> bytes | None:
        """The ego's BSM carrying its (noisy, faulted) GNSS fix."""
        ego = self.state.ego
        if ego is None or not self.live(now_s):
            return None
        fix: GnssFix | None = self._noise.fix(ego)  # drawn with or without a fault
        for f in self._faults:
            fix = f.fix(now_s, ego, fix) if fix is not None else None
        if fix is None:
            self.counters["gnss.faulted"] += 1
            return None
        offset_s = sum(f.gnss_clock_offset_s(now_s) for f in self._faults)
        return self._encode(
            "gnss", lambda: encode_frame(self._bsm.build(ego, fix, now_s, offset_s))
        )

    def connected_frames(self, now_s: float) -> list[bytes]:
        """BSMs of the connected vehicles (each with its own GNSS noise)."""
        if not self.live(now_s):
            return []
        frames = []
        for v in self.state.connected_vehicles():
            frame = self._encode(
                "bsm", lambda v=v: encode_frame(self._bsm.build(v, self._noise.fix(v), now_s))
            )
            if frame is not None:
                frames.append(self._secured(frame, now_s))
        return frames

    def _secured(self, frame: bytes, now_s: float) -> bytes:
        if self._signer is None:
            return frame
        return self._signer.sign(frame, PSID_BSM, self._utc_at(now_s), now_s)

    def _can_stamp_s(self, now_s: float) -> float:
        """A CAN frame's timestamp: the vehicle's clock (ahead by any clock fault)."""
        return now_s + sum(f.can_clock_offset_s(now_s) for f in self._faults)

    def dynamics_frame(self, now_s: float) -> can.Message | None:
        dynamics = self.state.dynamics()
        if dynamics is None or not self.live(now_s):
            return None
        for f in self._faults:
            dynamics = f.dynamics(now_s, dynamics) if dynamics is not None else None
        if dynamics is None:
            self.counters["can.faulted"] += 1
            return None
        return self._encode("can", lambda: dbc.encode(dynamics, self._can_stamp_s(now_s)))

    def radar_frame(self, now_s: float) -> can.Message | None:
        """RADAR_LEAD, only while a lead is within radar range (and the radar is fitted)."""
        ego = self.state.ego
        if not self._settings.radar_enabled or ego is None or not self.live(now_s):
            return None
        lead = self.state.radar_lead()
        for f in self._faults:
            lead = f.radar(now_s, lead, ego)
        if lead is None:
            return None
        return self._encode("radar", lambda: dbc.encode(lead, self._can_stamp_s(now_s)))

    def relays(self, now_s: float) -> bool:
        """Whether a frame heard over the air is handed on now (ego within V2X range)."""
        distance_m = self.state.rsu_distance_m()
        if not all(f.hears(now_s, distance_m) for f in self._faults):
            self.counters["air.faulted"] += 1
            return False
        relay = self.state.in_rsu_range()
        self.counters["air.relayed" if relay else "air.out_of_range"] += 1
        return relay
