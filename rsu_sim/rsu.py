"""The roadside unit's logic: latest controller truth in, SPaT and MAP frames out.

Pure (no bus): the process hands it each truth sample with its arrival time and asks it for
the frame to broadcast on its timers. A truth that does not parse is counted and logged; a
controller that went quiet (no truth for `truth_max_age_s`) gets no SPaT at all, the way a
real RSU stops broadcasting what it no longer knows. With a signer, every frame goes out as
IEEE 1609.2 SignedData under PSID 0x82, generated at the send time.
"""

from __future__ import annotations

import logging
from collections import Counter
from collections.abc import Callable
from datetime import datetime

from rlrws.bus.rejects import LogLimiter, reject
from rlrws.dot2.certificates import PSID_SPAT_MAP
from rlrws.dot2.secured import Signer
from rlrws.j2735 import EncodeError, MapData, Spat, encode_frame
from rlrws.messages.base import MessageError
from rlrws.messages.faults import KINDS, RSU
from rlrws.messages.geometry import WorldGeometry
from rlrws.messages.truth import SignalTruth
from rsu_sim.faults import RsuContext, RsuFault
from rsu_sim.mapdata import build_map
from rsu_sim.settings import RsuSettings
from rsu_sim.spat import SpatBuilder

log = logging.getLogger(__name__)


class Rsu:
    """One RSU: the MAP encoded once from the geometry, a SPaT per call from the truth."""

    def __init__(
        self,
        settings: RsuSettings,
        geometry: WorldGeometry,
        utc_at: Callable[[float], datetime],
        signer: Signer | None = None,
    ) -> None:
        self._utc_at = utc_at
        self._signer = signer
        self.intersection_id = (
            settings.intersection_id
            if settings.intersection_id is not None
            else geometry.intersection_id
        )
        self._map = build_map(geometry.model_copy(update={"intersection_id": self.intersection_id}))
        self._map_frame = encode_frame(self._map)
        self._faulted_map: tuple[MapData, bytes] | None = None  # the last, encoded once
        context = RsuContext(utc_at, self.intersection_id)
        self._faults: list[RsuFault] = [KINDS.build(f, context, at=(RSU,)) for f in settings.faults]
        self._truth_max_age_s = settings.truth_max_age_s
        self._spat = SpatBuilder(self.intersection_id, utc_at, settings.max_events)
        self._truth: SignalTruth | None = None
        self._truth_arrived_s: float | None = None
        self.counters: Counter[str] = Counter()
        self._rejects_log = LogLimiter(log)

    def on_truth(self, payload: bytes, now_s: float) -> None:
        self.counters["truth.received"] += 1
        try:
            self._truth = SignalTruth.from_json(payload)
        except MessageError as exc:
            reject(self.counters, "truth", str(exc), self._rejects_log)
            return
        self._truth_arrived_s = now_s

    def _secured(self, frame: bytes, now_s: float) -> bytes:
        if self._signer is None:
            return frame
        return self._signer.sign(frame, PSID_SPAT_MAP, self._utc_at(now_s), now_s)

    def map_frame(self, now_s: float) -> bytes | None:
        """The MAP to send now: the same bytes every time, unless a fault changes it (None:
        a fault keeps it off the air) or each is signed."""
        content: MapData | None = self._map
        for fault in self._faults:
            if content is not None:
                content = fault.map(content, now_s)
        if content is None:
            self.counters["map.faulted"] += 1
            return None
        if content == self._map:
            return self._secured(self._map_frame, now_s)
        if self._faulted_map is None or self._faulted_map[0] != content:
            try:
                self._faulted_map = (content, encode_frame(content))
            except EncodeError as exc:
                self.counters["map.encode_errors"] += 1
                log.warning("faulted MAP does not encode: %s", exc)
                return None
        return self._secured(self._faulted_map[1], now_s)

    def truth_fresh(self, now_s: float) -> bool:
        arrived = self._truth_arrived_s
        return arrived is not None and now_s - arrived <= self._truth_max_age_s

    def spat_frame(self, now_s: float) -> bytes | None:
        """The SPaT to send now, or None (no fresh truth, or it does not encode)."""
        if self._truth is None or not self.truth_fresh(now_s):
            self.counters["spat.withheld"] += 1
            return None
        spat: Spat | None = self._spat.build(self._truth, now_s)
        for fault in self._faults:
            if spat is not None:
                spat = fault.spat(spat, now_s)
        if spat is None:
            self.counters["spat.faulted"] += 1
            return None
        try:
            frame = encode_frame(spat)
        except EncodeError as exc:
            self.counters["spat.encode_errors"] += 1
            log.warning("SPaT does not encode: %s", exc)
            return None
        self.counters["spat.sent"] += 1
        return self._secured(frame, now_s)
