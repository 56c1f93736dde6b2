"""The warner's shell logic: decoded bus inputs -> core observations -> one warning per cycle.

No bus and no clock here: the process hands every payload with its arrival time on the
warner's clock (when it arrived, not when it is handled: an input's age counts from there),
and calls `predict`/`warn` on its timers. Everything that can be wrong with an input
(undecodable bytes, a message of the wrong type, an implausible value, a fix off the map) is
counted and logged, never raised, so the warner keeps running on whatever it still has.
"""

from __future__ import annotations

import logging
import math
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass
from datetime import datetime
from typing import Any

import can

from rlrws.app.consistency import (
    clock_disagreement,
    controller_not_normal,
    end_times_contradict,
    intersection_stamp,
    map_mismatch,
    stale_stamp,
    stamp_offset_s,
    timing_missing,
)
from rlrws.app.freshness import Freshness, Input, StalenessSettings
from rlrws.app.inputs import InputSettings
from rlrws.app.intersections import IntersectionStore
from rlrws.app.monitor import ConflictMonitor, MonitorSettings
from rlrws.app.output import no_advice
from rlrws.app.plausibility import (
    PlausibilitySettings,
    clock_offset,
    gnss_frozen,
    gnss_jump,
    implausible_speed,
    speed_disagreement,
)
from rlrws.app.spat_timing import ArrivalLag, SpatTimingSettings, made_conservative
from rlrws.bus import dbc
from rlrws.bus.rejects import LogLimiter, reject
from rlrws.common.types import (
    FilterEstimate,
    SignalTiming,
    TrafficPrediction,
    VehicleState,
    WarningOutput,
    WarningStatus,
)
from rlrws.core.protocol import WarnerCore
from rlrws.dot2.certificates import PSID_OF_MESSAGE_ID
from rlrws.dot2.verify import Refused, Verifier
from rlrws.j2735 import Bsm, DecodeError, IntersectionRef, MapData, Spat, decode_frame
from rlrws.j2735.frame import peek_message_id
from rlrws.j2735.matching import MatcherSettings, MatchResult
from rlrws.j2735.timefields import moy_and_dsecond
from rlrws.j2735.timing import SpatReference, SpatTimeSource, movement_timing, spat_reference
from rlrws.messages.can_frames import RadarLead, VehicleDynamics
from rlrws.messages.prediction import PredictionMessage

log = logging.getLogger(__name__)


_ADVISING = frozenset({WarningStatus.OK, WarningStatus.FALLBACK})
"""The statuses whose warning shows a value: an alarm takes it back (`WarnerShell.alarm`)."""


@dataclass(frozen=True, slots=True)
class _Fix:
    """A decoded BSM core as the shell needs it, with its arrival time."""

    arrived_s: float
    lat_deg: float
    lon_deg: float
    heading_deg: float | None
    speed_mps: float | None
    accel_mps2: float | None


@dataclass(frozen=True, slots=True)
class Belief:
    """What a core believed when it made the warning at `t_s`: the traffic prediction it
    planned against and its filter's estimate behind it (None: it says none)."""

    t_s: float
    prediction: TrafficPrediction
    estimate: FilterEstimate | None

    def message(self) -> PredictionMessage:
        """The `P/warner/prediction` sample (made when it is sent, after the warning)."""
        return PredictionMessage.of(self.t_s, self.prediction, self.estimate)


@dataclass(frozen=True, slots=True)
class Cycle:
    """One warning cycle's result: the output, why, what the shell saw and, when the core
    planned it against a traffic prediction, what it believed (`believed`)."""

    output: WarningOutput
    reason: str
    diagnostics: dict[str, Any]
    believed: Belief | None = None


def believed(now_s: float, diagnostics: object) -> Belief | None:
    """What a core's diagnostics say it believed: a core that predicts says what it planned
    against in `prediction` (a TrafficPrediction) and what its filter believed in `estimate`
    (a FilterEstimate); None for a core that says neither (the baseline)."""
    prediction = getattr(diagnostics, "prediction", None)
    if not isinstance(prediction, TrafficPrediction):
        return None
    estimate = getattr(diagnostics, "estimate", None)
    return Belief(now_s, prediction, estimate if isinstance(estimate, FilterEstimate) else None)


def message_psid(frame: bytes) -> int | None:
    """The PSID a V2X frame's message type is signed under (None: a type the warner does not
    read, which decoding refuses anyway)."""
    message_id = peek_message_id(frame)
    return None if message_id is None else PSID_OF_MESSAGE_ID.get(message_id)


def _fix(bsm: Bsm, arrived_s: float) -> _Fix | None:
    c = bsm.core
    if c.lat_deg is None or c.lon_deg is None:
        return None
    return _Fix(arrived_s, c.lat_deg, c.lon_deg, c.heading_deg, c.speed_mps, c.accel_long_mps2)


class WarnerShell:
    """Holds the latest of every input and turns them into the core's observations.

    SPaT and MAP are held per intersection (`IntersectionStore`); the intersection in use is
    the one whose MAP lane the ego is matched to, and the SPaT and MAP ages the warning is
    judged by are that intersection's (with the ego on no lane: those heard last).

    `utc_at(t)` maps the warner's clock to UTC and `to_clock_s(utc)` back (the clock's
    mapping): SPaT times arrive as UTC TimeMarks and leave as warner-clock seconds, read as
    `spat_timing` says (`rlrws.app.spat_timing`: trusted likely times, the arrival lag).
    """

    def __init__(
        self,
        core: WarnerCore,
        algorithm: str,
        staleness: StalenessSettings,
        utc_at: Callable[[float], datetime],
        to_clock_s: Callable[[datetime], float],
        matcher: MatcherSettings | None = None,
        inputs: InputSettings | None = None,
        plausibility: PlausibilitySettings | None = None,
        verifier: Verifier | None = None,
        spat_timing: SpatTimingSettings | None = None,
        monitor: MonitorSettings | None = None,
    ) -> None:
        self._core = core
        self._verifier = verifier
        self._algorithm = algorithm
        self._staleness = staleness
        self._utc_at = utc_at
        self._to_clock_s = to_clock_s
        inputs = inputs or InputSettings()
        self._max_connected = inputs.max_connected
        self._plausibility = plausibility or PlausibilitySettings()
        self._evicted = 0  # connected vehicles dropped by the cap since the last warning
        self.freshness = Freshness(staleness)
        self.counters: Counter[str] = Counter()
        self._rejects_log = LogLimiter(log)
        self._intersections = IntersectionStore(
            inputs.intersections, staleness.map_max_age_s, matcher
        )
        self._spat_timing = spat_timing or SpatTimingSettings()
        self._lags = ArrivalLag(self._spat_timing, inputs.intersections.max_intersections)
        self._monitor = ConflictMonitor(monitor)
        self._ego: _Fix | None = None
        self._still: tuple[float, float, float] | None = None  # last (lat, lon), since when
        self._gnss_suspect: tuple[float, str] | None = None  # (when, why) a fix was refused
        self._can_suspect: str | None = None  # CAN and GNSS disagree at the last prediction
        self._dynamics: VehicleDynamics | None = None
        self._radar: RadarLead | None = None
        self._connected: dict[bytes, _Fix] = {}
        self._connected_matches: dict[bytes, MatchResult] = {}  # their last, for hysteresis
        self._match: MatchResult | None = None
        self._timing: SignalTiming | None = None
        self._spat_time_source: SpatTimeSource | None = None
        self._ego_state: VehicleState | None = None
        self._lead_state: VehicleState | None = None
        self._connected_states: tuple[VehicleState, ...] = ()
        self._last_status: WarningStatus | None = None  # of the last warning issued

    @property
    def connected_tracked(self) -> int:
        """How many connected vehicles the shell holds (at most twice `max_connected` between
        two predictions, at most `max_connected` after one)."""
        return len(self._connected)

    # --- inputs ---------------------------------------------------------------------------

    def reject(self, kind: str, why: str) -> None:
        reject(self.counters, kind, why, self._rejects_log)

    def on_can_error(self, why: str) -> None:
        """A CAN payload that is not even a frame (the transport could not decode it)."""
        self.counters["can.received"] += 1
        self.reject("can", why)

    def _decode(self, kind: str, payload: bytes) -> Spat | MapData | Bsm | None:
        self.counters[f"{kind}.received"] += 1
        try:
            return decode_frame(payload)
        except DecodeError as exc:
            self.reject(kind, str(exc))
            return None

    def _verified(self, payload: bytes, now_s: float) -> bytes | None:
        """The V2X frame in `payload` once its IEEE 1609.2 signature checks out (every check
        of `rlrws.dot2.verify`), or None, counted as `v2x.security.<reason>` and rejected.
        Without a verifier (signatures not required) the payload as it is."""
        if self._verifier is None:
            return payload
        try:
            frame = self._verifier.verify(payload, self._utc_at(now_s))
        except Refused as exc:
            self.counters["v2x.received"] += 1
            self.counters[f"v2x.security.{exc.reason}"] += 1
            self.reject("v2x", f"security {exc}")
            return None
        self.counters["v2x.verified"] += 1
        return frame

    def on_v2x(self, payload: bytes, now_s: float) -> None:
        """A frame the OBU handed on: SPaT, MAP or a connected vehicle's BSM (signed when
        the settings require it: only what verifies goes further)."""
        frame = self._verified(payload, now_s)
        if frame is None:
            return
        payload = frame
        # an RSU repeats the same MAP bytes every second: decoding them (a few ms) again
        # would change nothing
        if self._intersections.map_repeated(payload, now_s):
            self.counters["v2x.received"] += 1
            self.counters["v2x.decoded"] += 1
            self._judge_by(self._in_use())
            return
        msg = self._decode("v2x", payload)
        match msg:
            case Spat():
                self._measure_lag(msg, now_s)
                refused = self._intersections.on_spat(msg, now_s)
                self._monitor.on_spat(msg, now_s, self._intersections, self._utc_at(now_s))
                for why in refused:
                    self.reject("v2x", f"SPaT not taken: {why}")
                if len(refused) == len(msg.intersections):
                    return
                self._judge_by(self._in_use())
            case MapData() if not msg.intersections:
                self.reject("v2x", "MAP not taken: it holds no intersection")
                return
            case MapData():
                changed, refused = self._intersections.on_map(msg, payload, now_s)
                for why in refused:
                    self.reject("v2x", f"MAP not taken: {why}")
                if changed:
                    self.counters["map.changed"] += 1
                if len(refused) == len(msg.intersections):
                    return
                self._judge_by(self._in_use())
            case Bsm():
                fix = _fix(msg, now_s)
                if fix is None:
                    self.reject("v2x", "connected BSM without a position")
                    return
                why = implausible_speed(self._plausibility, fix.speed_mps)
                if why is not None:
                    self.reject("v2x", f"implausible connected BSM: {why}")
                    return
                self._connected[msg.core.temp_id] = fix
                if len(self._connected) > 2 * self._max_connected:  # pruned in bulk: cheap
                    self._keep_nearest_connected()
            case None:
                return
        self.counters["v2x.decoded"] += 1

    def _measure_lag(self, spat: Spat, now_s: float) -> None:
        """Each intersection's arrival lag (its stamp to `now_s`), into its running lag."""
        arrived_utc = self._utc_at(now_s)
        for inter in spat.intersections:
            self._lags.heard(inter.ref, intersection_stamp(spat, inter, arrived_utc), arrived_utc)

    def on_gnss(self, payload: bytes, now_s: float) -> None:
        """The ego's own BSM (its GNSS fix in BSMcoreData)."""
        msg = self._decode("gnss", payload)
        if msg is None:
            return
        if not isinstance(msg, Bsm):
            self.reject("gnss", f"expected a BSM, got {type(msg).__name__}")
            return
        fix = _fix(msg, now_s)
        if fix is None:
            self.reject("gnss", "BSM without a position")
            return
        last = self._ego
        why = self._suspect_fix(msg, fix, now_s) or gnss_jump(
            self._plausibility,
            (last.arrived_s, last.lat_deg, last.lon_deg, last.speed_mps) if last else None,
            (fix.arrived_s, fix.lat_deg, fix.lon_deg, fix.speed_mps),
        )
        if why is not None:
            self._gnss_suspect = (now_s, why)
            self.reject("gnss", f"implausible fix: {why}")
            return
        self._ego = fix
        self.freshness.seen(Input.GNSS, now_s)
        self.counters["gnss.decoded"] += 1

    def _suspect_fix(self, bsm: Bsm, fix: _Fix, now_s: float) -> str | None:
        """Why a fix that decodes is from a receiver gone wrong: stamped by a clock that is
        off (its age is unknown), or a position repeated while its speed says it moved (a
        frozen receiver). The warning is degraded while such fixes arrive."""
        _, own_ms = moy_and_dsecond(self._utc_at(now_s))
        why = clock_offset(self._plausibility, bsm.core.dsecond_ms, own_ms)
        if why is not None:
            return why
        position = (fix.lat_deg, fix.lon_deg)
        if self._still is None or self._still[:2] != position:
            self._still = (*position, now_s)
        return gnss_frozen(self._plausibility, now_s - self._still[2], fix.speed_mps)

    def on_can(self, msg: can.Message, now_s: float) -> None:
        """A vehicle CAN frame; ids the DBC does not define are counted and ignored."""
        self.counters["can.received"] += 1
        try:
            frame = dbc.decode(msg)
        except dbc.DbcError as exc:
            self.reject("can", str(exc))
            return
        match frame:
            case VehicleDynamics():
                self._dynamics = frame
                self.freshness.seen(Input.CAN, now_s)
            case RadarLead():
                self._radar = frame
                self.freshness.seen(Input.RADAR, now_s)
            case _:
                self.counters["can.ignored"] += 1
                return
        self.counters["can.decoded"] += 1

    # --- observations ---------------------------------------------------------------------

    def _ego_observation(self, now_s: float) -> VehicleState | None:
        """The ego on its ingress lane: x from the MAP match, speed/accel from CAN if fresh."""
        ego, matcher, last = self._ego, self._intersections.matcher, self._match
        self._match = None
        if ego is None or matcher is None:
            return None
        self._match = matcher.match(ego.lat_deg, ego.lon_deg, ego.heading_deg, ego.speed_mps, last)
        if not self._match.on_ingress or self._match.distance_to_stop_bar_m is None:
            return None
        self._can_suspect = None
        if self._dynamics is not None and self.freshness.fresh(Input.CAN, now_s):
            speed, accel = self._dynamics.speed_mps, self._dynamics.accel_mps2
            self._can_suspect = speed_disagreement(self._plausibility, speed, ego.speed_mps)
        else:
            speed, accel = ego.speed_mps, ego.accel_mps2
        if speed is None:
            return None
        return VehicleState(
            stamp_s=ego.arrived_s,
            x_m=-self._match.distance_to_stop_bar_m,
            v_mps=speed,
            a_mps2=accel if accel is not None else 0.0,
        )

    def _lead_observation(self, ego: VehicleState, now_s: float) -> VehicleState | None:
        radar = self._radar
        if radar is None or not radar.valid or not self.freshness.fresh(Input.RADAR, now_s):
            return None
        return VehicleState(
            stamp_s=now_s - (self.freshness.age_s(Input.RADAR, now_s) or 0.0),
            x_m=ego.x_m + radar.range_m,
            v_mps=max(0.0, ego.v_mps + radar.range_rate_mps),
        )

    def _expire_connected(self, now_s: float) -> None:
        """Forget connected vehicles not heard within GNSS's age limit, keep the nearest."""
        limit_s = self._staleness.gnss_max_age_s
        self._connected = {
            k: f for k, f in self._connected.items() if now_s - f.arrived_s <= limit_s
        }
        self._connected_matches = {
            k: m for k, m in self._connected_matches.items() if k in self._connected
        }
        if len(self._connected) > self._max_connected:
            self._keep_nearest_connected()

    def _keep_nearest_connected(self) -> None:
        """The `max_connected` nearest to the ego (without an ego fix: the latest heard)."""
        ego = self._ego
        if ego is None:
            ranked = sorted(self._connected.items(), key=lambda kv: -kv[1].arrived_s)
        else:
            scale = math.cos(math.radians(ego.lat_deg)) ** 2
            ranked = sorted(
                self._connected.items(),
                key=lambda kv: (
                    (kv[1].lat_deg - ego.lat_deg) ** 2 + scale * (kv[1].lon_deg - ego.lon_deg) ** 2
                ),
            )
        evicted = len(ranked) - self._max_connected
        self._connected = dict(ranked[: self._max_connected])
        self._evicted += evicted
        self.counters["connected.evicted"] += evicted

    def _connected_observations(self, now_s: float) -> tuple[VehicleState, ...]:
        """Connected vehicles matched on the ego's lane, from BSMs no older than GNSS's limit."""
        matcher, ego = self._intersections.matcher, self._match
        if matcher is None or ego is None or not ego.on_ingress:
            return ()
        out = []
        lasts, self._connected_matches = self._connected_matches, {}
        for key, fix in self._connected.items():
            m = matcher.match(
                fix.lat_deg, fix.lon_deg, fix.heading_deg, fix.speed_mps, lasts.get(key)
            )
            self._connected_matches[key] = m
            on_ego_lane = (m.intersection, m.lane_id) == (ego.intersection, ego.lane_id)
            if not on_ego_lane or m.distance_to_stop_bar_m is None:
                continue
            if fix.speed_mps is None:
                continue
            out.append(
                VehicleState(
                    stamp_s=fix.arrived_s,
                    x_m=-m.distance_to_stop_bar_m,
                    v_mps=fix.speed_mps,
                    a_mps2=fix.accel_mps2 or 0.0,
                )
            )
        return tuple(sorted(out, key=lambda v: v.x_m))

    def _signal_observation(self) -> tuple[SignalTiming | None, SpatTimeSource | None]:
        """The ego's signal group's timing from the SPaT of the intersection it is matched to,
        and where the hour of its TimeMarks came from."""
        match = self._match
        if match is None or match.intersection_id is None or match.signal_group is None:
            return None, None
        heard = self._intersections.spat(match.intersection)
        if heard is None:
            return None, None
        spat, arrived_s = heard.message, heard.arrived_s
        reference = spat_reference(spat, match.intersection_id, self._utc_at(arrived_s))
        if reference is None:
            return None, None
        timing = movement_timing(
            spat,
            match.intersection_id,
            match.signal_group,
            reference.utc,
            self._to_clock_s,
            stamp_s=self._spat_created_s(reference, arrived_s),
            likely_min_confidence=self._spat_timing.likely_min_confidence,
        )
        if timing is None:
            return None, None
        lag_s = stamp_offset_s(spat, self._utc_at(arrived_s))  # what its timing is late by
        timing = made_conservative(timing, lag_s, self._staleness.spat_clock_tolerance_s)
        return timing, reference.source

    def _spat_created_s(self, reference: SpatReference, arrived_s: float) -> float:
        """When the RSU made this SPaT: its own moy + timeStamp on our clock (the arrival time
        when it carries none). The age of the signal data at a decision is measured from it."""
        if reference.source is not SpatTimeSource.MOY:
            return arrived_s
        # a sender clock ahead of ours must not make data look younger than now
        return min(self._to_clock_s(reference.utc), arrived_s)

    def predict(self, now_s: float) -> None:
        """The 0.2 s timer: refresh every observation, then run the core's prediction."""
        self._expire_connected(now_s)
        self._intersections.expire(now_s)
        ego = self._ego_observation(now_s)
        self._ego_state = ego
        self._timing, self._spat_time_source = self._signal_observation()
        self._judge_by(self._in_use())
        self._lead_state, self._connected_states = None, ()
        if ego is None or not ego.is_finite():
            return
        self._lead_state = self._lead_observation(ego, now_s)
        self._connected_states = self._connected_observations(now_s)
        self._core.observe_ego(ego)
        self._core.observe_lead(self._lead_state)
        self._core.observe_connected(self._connected_states)
        self._core.observe_signal(self._timing)
        self._core.predict(now_s)

    # --- the warning ----------------------------------------------------------------------

    def _in_use(self) -> IntersectionRef | None:
        """The intersection the ego is matched to (None: it is on no ingress lane)."""
        m = self._match
        return m.intersection if m is not None and m.on_ingress else None

    def _judge_by(self, ref: IntersectionRef | None) -> float | None:
        """Make the SPaT and MAP ages those of `ref` (None: those heard last); returns when
        its SPaT arrived (None: none held)."""
        spat, map_data = self._intersections.spat(ref), self._intersections.map(ref)
        self.freshness.heard(Input.MAP, map_data.arrived_s if map_data else None)
        spat_arrived_s = spat.arrived_s if spat else None
        self.freshness.heard(Input.SPAT, spat_arrived_s)
        return spat_arrived_s

    def _diagnostics(self, now_s: float, ref: IntersectionRef | None) -> dict[str, Any]:
        m, ego = self._match, self._ego_state
        spats_held, maps_held = self._intersections.held
        return {
            # the intersection whose MAP the ego is matched to and whose SPaT is used
            "intersection": str(ref) if ref is not None else None,
            "intersections_held": {"spat": spats_held, "map": maps_held},
            "lane_id": m.lane_id if m else None,
            "signal_group": m.signal_group if m else None,
            "match": m.reason if m and not m.on_ingress else None,
            "ego_x_m": ego.x_m if ego else None,
            "ego_v_mps": ego.v_mps if ego else None,
            "lead_x_m": self._lead_state.x_m if self._lead_state else None,
            "connected_on_lane": len(self._connected_states),
            "phase_now": str(self._timing.phase_at(now_s)) if self._timing else None,
            # "moy": TimeMarks resolved by the SPaT's own time; "local_clock": it carries
            # none, so by this warner's UTC clock
            "spat_time_source": self._spat_time_source,
            # the intersection's running arrival lag (s from a SPaT's stamp to its arrival)
            "spat_lag_s": self._lags.lag_s(ref),
        }

    def warn(self, now_s: float, lost: str | None = None) -> Cycle:
        """The 1 s timer: the core's warning, or an uncoloured no-advice when the inputs are
        stale, when inputs were lost since the last warning (`lost`: what the node's
        backlogs lost; or vehicles beyond the tracked cap) or when the ego is not on an
        ingress lane (the core would reuse its last ego)."""
        ref = self._in_use()
        spat_arrived_s = self._judge_by(ref)
        degraded = self._degradation(now_s, ref, self._overload(lost))
        if degraded is not None:
            return self._degraded(now_s, ref, spat_arrived_s, degraded)
        diagnostics = self._diagnostics(now_s, ref)
        unsignalled = self._unsignalled()
        if self._ego_state is None or unsignalled is not None:
            reason = unsignalled or (self._match.reason if self._match else None) or "no ego state"
            out = no_advice(now_s, WarningStatus.NO_SPAT, self._algorithm, spat_arrived_s)
        else:
            out = self._core.warn(now_s)
            core_diagnostics = self._core.diagnostics
            reason = core_diagnostics.reason
            if self._timing is not None and self._timing.caveat is not None:
                reason = f"{reason} ({self._timing.caveat})"
            return self._issued(Cycle(out, reason, diagnostics, believed(now_s, core_diagnostics)))
        return self._issued(Cycle(output=out, reason=reason, diagnostics=diagnostics))

    def _unsignalled(self) -> str | None:
        """Why the ego's lane has no signal to warn for: it is matched to an ingress lane whose
        MAP connections name no signal group (or only 0, J2735's "not available")."""
        m = self._match
        if m is None or not m.on_ingress or m.signal_group is not None:
            return None
        return (
            f"lane {m.lane_id} of intersection {m.intersection}: no signal group in its MAP "
            "connections (0 is J2735's 'not available'), no signal to warn for"
        )

    @property
    def advising(self) -> bool:
        """The last warning issued gave advice (ok, fallback): a value is on the display."""
        return self._last_status in _ADVISING

    def alarm(self, now_s: float, lost: str | None = None) -> Cycle | None:
        """At a prediction between two warnings: the degraded warning to publish at once if
        the last one issued gave advice (ok, fallback: a value on the display) and the
        inputs, as just refreshed, make it degraded
        (the checks of `warn`, the core not asked; `lost`: as for `warn`, not yet taken as
        the cycle's). None otherwise. A fault thus shows within one prediction period of
        reaching the inputs instead of at the next warning; recovery waits for the next
        warning, which is the core's again."""
        if not self.advising:  # nothing shown to take back
            return None
        ref = self._in_use()
        spat_arrived_s = self._judge_by(ref)
        degraded = self._degradation(now_s, ref, self._overload(lost, taken=False))
        if degraded is None:
            return None
        self.counters["alarms"] += 1  # what it says the next warning says again, whole
        return self._degraded(now_s, ref, spat_arrived_s, degraded)

    def _degradation(
        self, now_s: float, ref: IntersectionRef | None, overload: str | None
    ) -> tuple[str, str | None] | None:
        """Why no warning can be trusted now and the counter that counts it (None for stale
        inputs: the warning's ages say which), or None: stale, overload, inconsistent,
        implausible, the first that holds."""
        stale = self.freshness.stale(now_s)
        implausible = self._implausible(now_s)
        if stale:  # what else holds is said too: a drop is never left unsaid
            reason = "stale: " + ", ".join(str(s) for s in stale)
            also = [why for why in (overload, implausible) if why is not None]
            if also:
                reason += f" ({'; '.join(also)})"
            return reason, "overload" if overload is not None else None
        if overload is not None:
            return overload, "overload"
        inconsistent = self._inconsistent(now_s, ref)
        if inconsistent is not None:
            return inconsistent, "inconsistent"
        if implausible is not None:
            return implausible, "implausible"
        return None

    def _degraded(
        self,
        now_s: float,
        ref: IntersectionRef | None,
        spat_arrived_s: float | None,
        degradation: tuple[str, str | None],
    ) -> Cycle:
        """The uncoloured warning of a `_degradation`, counted."""
        reason, counter = degradation
        if counter is not None:
            self.counters[counter] += 1
        out = no_advice(now_s, WarningStatus.DEGRADED, self._algorithm, spat_arrived_s)
        return self._issued(Cycle(out, reason, self._diagnostics(now_s, ref)))

    def _issued(self, cycle: Cycle) -> Cycle:
        self._last_status = cycle.output.status
        self.counters[f"warning.{cycle.output.status}"] += 1
        return cycle

    def _implausible(self, now_s: float) -> str | None:
        """Why the inputs cannot be trusted although they arrive: a fix refused within GNSS's
        age limit (clock offset, frozen receiver, a jump), CAN and GNSS speeds that disagree."""
        parts = []
        suspect = self._gnss_suspect
        if suspect is not None and now_s - suspect[0] <= self._staleness.gnss_max_age_s:
            parts.append(f"gnss {suspect[1]}")
        if self._can_suspect is not None:
            parts.append(f"can {self._can_suspect}")
        return "implausible: " + "; ".join(parts) if parts else None

    def _inconsistent(self, now_s: float, ref: IntersectionRef | None) -> str | None:
        """Why the SPaT in use (that of `ref`; None: the last heard) cannot be trusted
        although it is fresh: its timestamp far from its arrival or older than its usual lag
        allows, its intersection's MAP it does not go with, a controller not running normally
        or end times that contradict each other (`_timing_refused`), the ego's movement
        without timing, states or timing that contradict its MAP or its previous SPaTs (the
        conflict monitor)."""
        heard = self._intersections.spat(ref)
        if heard is None:
            return None
        spat, match = heard.message, self._match
        offset_s = stamp_offset_s(spat, self._utc_at(heard.arrived_s))
        why = clock_disagreement(
            offset_s, self._staleness.spat_clock_tolerance_s, self._spat_timing.lag_bound_s
        ) or stale_stamp(
            None if offset_s is None else offset_s + now_s - heard.arrived_s,
            self._lags.lag_s(spat.intersections[0].ref),
            self._staleness.spat_max_age_s,
        )
        geometry = self._intersections.map(spat.intersections[0].ref) if why is None else None
        if geometry is not None:
            why = map_mismatch(spat, geometry.message)
        if why is None:
            why = self._timing_refused(spat, heard.arrived_s)
        if why is None:
            why = timing_missing(self._timing, match.signal_group if match else None, now_s)
        if why is None:  # the conflict monitor (rlrws.app.monitor): states, ends, yellows
            why = self._monitor.reason(spat.intersections[0].ref)
        return why

    def _timing_refused(self, spat: Spat, arrived_s: float) -> str | None:
        """Why the held SPaT's timing is not followed at all (J2735 semantics,
        `rlrws.app.consistency`): a controller not running normally (failure flash, manual
        control, stop time, off), a minEndTime after its maxEndTime."""
        why = controller_not_normal(spat)
        reference = spat_reference(spat, spat.intersections[0].id, self._utc_at(arrived_s))
        if why is None and reference is not None:
            why = end_times_contradict(spat, reference.utc)
        return why

    def _overload(self, lost: str | None, taken: bool = True) -> str | None:
        """Why this cycle's inputs are incomplete (None: they are not); `taken`: the cycle
        ends here, the count of evicted vehicles starts again."""
        parts = [lost] if lost else []
        if self._evicted:
            parts.append(f"{self._evicted} connected vehicles beyond the {self._max_connected}")
        if taken:
            self._evicted = 0
        return "overload: " + ", ".join(parts) if parts else None
