"""A red light running warner written from docs/protocol.md alone: `zenoh` and the standard
library, nothing of rlrws.

It decodes just enough UPER of the J2735 frames on `obu/v2x` (SPaT) and `obu/gnss` (the ego's
BSM: position, speed, heading), takes the stop bar from a geometry file (the rig's, or one
written by hand: the ingress lanes' stop bars and signal groups), and every `--period` seconds
publishes a warning on `warner/warning`: the deceleration that stops the ego 3 m before the
bar, as u = 20 * a (a following driver brakes at u / 20), when the light will not let it
pass; 0 (green, no advice) when it will; no colour when there is no SPaT, the SPaT is stale, the ego
is past the bar or its fix is missing. It never advises accelerating.

Run by the rig as the device under test:

    rlrws-hil run single-red --warner-cmd "python examples/zenoh_warner/warner.py"

It reads its connection from the environment (RLRWS_ZENOH_CONFIG, RLRWS_KEY_PREFIX,
RLRWS_NODE_NAME, RLRWS_CLOCK, RLRWS_UTC_EPOCH, RLRWS_EPOCH_UNIX_S, RLRWS_GEOMETRY_FILE) and
implements both clocks: realtime (messages on arrival, a wall-clock timer) and lockstep (the
grant/ack barrier).
"""

from __future__ import annotations

import argparse
import heapq
import json
import math
import os
import signal
import struct
import sys
import threading
import time
from collections import deque
from dataclasses import dataclass
from datetime import UTC, datetime, timedelta

import zenoh

# ---- UPER (X.691 unaligned) ------------------------------------------------------------


LOOPBACK = ("tcp/127.0.0.1:", "tcp/[::1]:")


def loopback_config(path: str) -> zenoh.Config:
    """The rig's Zenoh config file, refused unless it keeps to loopback: it connects only to
    tcp/127.0.0.1 (or [::1]) endpoints, listens nowhere and has multicast scouting off."""
    with open(path, encoding="utf-8") as handle:
        body = json.load(handle)
    endpoints = body.get("connect", {}).get("endpoints", [])
    listens = body.get("listen", {}).get("endpoints", [])
    multicast = body.get("scouting", {}).get("multicast", {}).get("enabled", True)
    if not endpoints or any(not e.startswith(LOOPBACK) for e in endpoints) or listens:
        raise SystemExit(f"{path}: not a loopback-only client config: connect {endpoints}")
    if multicast:
        raise SystemExit(f"{path}: multicast scouting must be off")
    return zenoh.Config.from_file(path)


class UperError(ValueError):
    """Bytes that are not the J2735 subset this warner reads."""


class Bits:
    """A reader of an unaligned PER bit stream."""

    def __init__(self, data: bytes) -> None:
        self.data = data
        self.pos = 0

    def bits(self, n: int) -> int:
        if self.pos + n > len(self.data) * 8:
            raise UperError("frame ends early")
        value = 0
        for _ in range(n):
            byte = self.data[self.pos >> 3]
            value = (value << 1) | ((byte >> (7 - (self.pos & 7))) & 1)
            self.pos += 1
        return value

    def int(self, lo: int, hi: int) -> int:
        """A constrained whole number lo..hi: the offset in ceil(log2(range)) bits."""
        span = hi - lo
        return lo + (self.bits(span.bit_length()) if span else 0)

    def length(self) -> int:
        """An unconstrained length determinant (fragmented lengths are not supported)."""
        if not self.bits(1):
            return self.bits(7)
        if not self.bits(1):
            return self.bits(14)
        raise UperError("fragmented length (over 16383) not supported")

    def octets(self, n: int) -> bytes:
        return bytes(self.bits(8) for _ in range(n))

    def open_type(self) -> bytes:
        return self.octets(self.length())

    def ia5(self, lo: int, hi: int) -> str:
        return "".join(chr(self.bits(7)) for _ in range(self.int(lo, hi)))

    def skip_extensions(self) -> None:
        """The extension additions of a SEQUENCE whose extension bit was set."""
        n = self.bits(6) + 1 if not self.bits(1) else self.length()
        present = [self.bits(1) for _ in range(n)]
        for flag in present:
            if flag:
                self.open_type()

    def skip_regional(self) -> None:
        for _ in range(self.int(1, 4)):
            self.bits(8)
            self.open_type()


def message_frame(data: bytes) -> tuple[int, bytes]:
    """(messageId, the inner message's bytes) of a MessageFrame."""
    r = Bits(data)
    if r.bits(1):
        raise UperError("MessageFrame extensions not supported")
    return r.int(0, 32767), r.open_type()


@dataclass
class Movement:
    signal_group: int
    states: list[tuple[int, int | None]]  # (MovementPhaseState, likelyTime or minEndTime)


@dataclass
class Spat:
    moy: int | None
    dsecond_ms: int | None
    movements: dict[int, Movement]


def _time_change(r: Bits) -> int | None:
    start, max_end, likely, conf, nxt = (r.bits(1) for _ in range(5))
    if start:
        r.bits(16)
    min_end = r.bits(16)
    if max_end:
        r.bits(16)
    likely_time = r.bits(16) if likely else None
    if conf:
        r.bits(4)
    if nxt:
        r.bits(16)
    return likely_time if likely_time is not None else min_end


def decode_spat(data: bytes) -> Spat:
    """The first intersection of a SPaT: its time stamp and each signal group's events."""
    r = Bits(data)
    ext, has_ts, has_name, has_reg = (r.bits(1) for _ in range(4))
    moy = r.int(0, 527040) if has_ts else None
    if has_name:
        r.ia5(1, 63)
    count = r.int(1, 32)
    dsecond = None
    movements: dict[int, Movement] = {}
    for index in range(count):
        i_ext = r.bits(1)
        o_name, o_moy, o_ts, o_lanes, o_assist, o_reg = (r.bits(1) for _ in range(6))
        if o_name:
            r.ia5(1, 63)
        if r.bits(1):  # IntersectionReferenceID.region
            r.bits(16)
        r.bits(16)  # id
        r.bits(7)  # revision
        r.bits(16)  # status
        i_moy = r.int(0, 527040) if o_moy else None
        i_ts = r.bits(16) if o_ts else None
        if o_lanes:
            for _ in range(r.int(1, 16)):
                r.bits(8)
        for _ in range(r.int(1, 255)):
            m_ext, m_name, m_assist, m_reg = (r.bits(1) for _ in range(4))
            if m_name:
                r.ia5(1, 63)
            group = r.bits(8)
            states = []
            for _ in range(r.int(1, 16)):
                e_ext, e_timing, e_speeds, e_reg = (r.bits(1) for _ in range(4))
                state = r.int(0, 9)
                end = _time_change(r) if e_timing else None
                if e_speeds:
                    raise UperError("AdvisorySpeedList not supported")
                if e_reg:
                    r.skip_regional()
                if e_ext:
                    r.skip_extensions()
                states.append((state, end))
            if m_assist:
                raise UperError("ManeuverAssistList not supported")
            if m_reg:
                r.skip_regional()
            if m_ext:
                r.skip_extensions()
            if index == 0:
                movements[group] = Movement(group, states)
        if o_assist:
            raise UperError("ManeuverAssistList not supported")
        if o_reg:
            r.skip_regional()
        if i_ext:
            r.skip_extensions()
        if index == 0:
            moy = i_moy if i_moy is not None else moy
            dsecond = i_ts
    del ext, has_reg  # the SPaT's own regional data and extensions come after: not needed
    return Spat(moy, dsecond, movements)


@dataclass
class Fix:
    lat_deg: float
    lon_deg: float
    speed_mps: float | None
    heading_deg: float | None


def decode_bsm_core(data: bytes) -> Fix:
    """Position, speed and heading of a BSM's BSMcoreData (the fields before them skipped)."""
    r = Bits(data)
    r.bits(3)  # extension bit, partII and regional presence
    r.bits(7 + 32 + 16)  # msgCnt, id, secMark
    lat = r.int(-900000000, 900000001)
    lon = r.int(-1799999999, 1800000001)
    r.bits(16 + 8 + 8 + 16 + 3)  # elev, accuracy, transmission
    speed = r.int(0, 8191)
    heading = r.int(0, 28800)
    if lat == 900000001 or lon == 1800000001:
        raise UperError("BSM position unavailable")
    return Fix(
        lat / 1e7,
        lon / 1e7,
        None if speed == 8191 else speed * 0.02,
        None if heading == 28800 else heading * 0.0125,
    )


# ---- the warning ---------------------------------------------------------------------

EARTH_M = 6371008.8
RED_STATES = {2, 3}  # stop-Then-Proceed, stop-And-Remain
YELLOW_STATES = {7, 8}  # clearances
GREEN_STATES = {5, 6}
SPAT_STALE_S = 1.0
FIX_STALE_S = 1.0
STOP_MARGIN_M = 3.0
"""Where the advised stop ends: this far before the bar (the driver reacts a cycle late)."""


def _enu(lat0: float, lon0: float, lat: float, lon: float) -> tuple[float, float]:
    """East, north metres of (lat, lon) from (lat0, lon0) (local flat earth)."""
    east = math.radians(lon - lon0) * EARTH_M * math.cos(math.radians(lat0))
    return east, math.radians(lat - lat0) * EARTH_M


@dataclass
class Approach:
    """An ingress lane: its stop bar, the direction of travel towards it, its signal group."""

    lat_deg: float
    lon_deg: float
    heading_deg: float
    signal_group: int
    half_width_m: float

    def gap_m(self, fix: Fix) -> tuple[float, float] | None:
        """(distance to the bar along the approach, lateral offset) or None if the ego does
        not drive this way."""
        if fix.heading_deg is not None:
            turn = (fix.heading_deg - self.heading_deg + 180.0) % 360.0 - 180.0
            if abs(turn) > 45.0:
                return None
        east, north = _enu(fix.lat_deg, fix.lon_deg, self.lat_deg, self.lon_deg)
        h = math.radians(self.heading_deg)
        along = east * math.sin(h) + north * math.cos(h)
        lateral = east * math.cos(h) - north * math.sin(h)
        return along, lateral


def load_approaches(path: str) -> list[Approach]:
    """The ingress lanes of a geometry file (`ingress[*].nodes_latlon`, the first node at the
    stop bar, the next upstream; `signal_group`; `width_m`)."""
    with open(path, encoding="utf-8") as handle:
        raw = json.load(handle)
    out = []
    for lane in raw["ingress"]:
        (lat0, lon0), (lat1, lon1) = lane["nodes_latlon"][:2]
        east, north = _enu(lat1, lon1, lat0, lon0)
        heading = math.degrees(math.atan2(east, north)) % 360.0
        out.append(Approach(lat0, lon0, heading, int(lane["signal_group"]), lane["width_m"] / 2))
    if not out:
        raise ValueError(f"{path}: no ingress lanes")
    return out


def color_of(u: float) -> str:
    return "green" if u < 10 else ("yellow" if u <= 60 else "red")


def warning(now_s: float, utc_now: datetime, state: Inputs, approaches: list[Approach]) -> dict:
    """One warning cycle: the documented JSON object."""

    def out(value: float, status: str, reason: str, **diag: object) -> dict:
        colored = status == "ok"
        return {
            "t_s": now_s,
            "value": value,
            "color": color_of(value) if colored else "none",
            "diameter": 0.2 + 0.8 * (min(max(value, -20.0), 100.0) + 20.0) / 120.0,
            "advised_accel_mps2": -value / 20.0 if colored else 0.0,
            "status": status,
            "algorithm": "zenoh-example",
            "solver": "none",
            "solver_status": "n/a",
            "solve_ms": 0.0,  # Warner.warn puts the decision's measured time here
            "spat_stamp_s": state.spat_at_s,
            "graded": True,
            "reason": reason,
            "inputs": {
                "spat": None if state.spat_at_s is None else now_s - state.spat_at_s,
                "gnss": None if state.fix_at_s is None else now_s - state.fix_at_s,
            },
            "counters": dict(state.rejected),
            "diagnostics": diag,
        }

    fix, spat = state.fix, state.spat
    if fix is None or state.fix_at_s is None or now_s - state.fix_at_s > FIX_STALE_S:
        return out(0.0, "degraded", "no fresh GNSS fix")
    if spat is None or state.spat_at_s is None:
        return out(0.0, "no_spat", "no SPaT")
    if now_s - state.spat_at_s > SPAT_STALE_S:
        return out(0.0, "degraded", "SPaT stale")
    best = None
    for approach in approaches:
        gap = approach.gap_m(fix)
        on_lane = gap is not None and abs(gap[1]) <= 2 * approach.half_width_m + 2.0
        if on_lane and (best is None or abs(gap[1]) < abs(best[1][1])):
            best = (approach, gap)
    if best is None:
        return out(0.0, "no_spat", "on no approach")
    approach, (gap_m, _lateral) = best
    if gap_m <= 0.0:
        return out(0.0, "passed", "past the stop bar", gap_m=gap_m)
    movement = spat.movements.get(approach.signal_group)
    if movement is None or not movement.states:
        return out(0.0, "no_spat", f"no signal group {approach.signal_group}")
    phase, end_mark = movement.states[0]
    remaining_s = _remaining_s(spat, end_mark, utc_now)
    v = fix.speed_mps or 0.0
    arrive_s = gap_m / v if v > 0.1 else math.inf
    if phase in GREEN_STATES:
        stop = remaining_s is not None and arrive_s > remaining_s
    elif phase in YELLOW_STATES:
        stop = remaining_s is None or arrive_s > remaining_s
    elif phase in RED_STATES:
        stop = remaining_s is None or arrive_s < remaining_s
    else:
        return out(0.0, "no_spat", f"signal state {phase} gives no timing")
    room_m = gap_m - STOP_MARGIN_M
    need = (v * v / (2.0 * room_m) if room_m > 0.1 else 5.0) if stop else 0.0
    value = min(100.0, 20.0 * need)
    return out(
        value,
        "ok",
        "stop needed" if stop else "can pass",
        gap_m=gap_m,
        phase=phase,
        remaining_s=remaining_s,
        signal_group=approach.signal_group,
    )


def _remaining_s(spat: Spat, mark: int | None, utc_now: datetime) -> float | None:
    """Seconds from now to a TimeMark, its hour taken from the SPaT's own stamp (the
    receiver's clock when the SPaT has none)."""
    if mark is None or mark >= 36001:
        return None
    if spat.moy is not None and spat.moy < 527040:
        ref = datetime(utc_now.year, 1, 1, tzinfo=UTC) + timedelta(minutes=spat.moy)
        if spat.dsecond_ms is not None and spat.dsecond_ms < 60000:
            ref += timedelta(milliseconds=spat.dsecond_ms)
        if (ref - utc_now).total_seconds() > 180 * 86400:  # stamped last year
            ref = ref.replace(year=utc_now.year - 1)
    else:
        ref = utc_now
    end = ref.replace(minute=0, second=0, microsecond=0) + timedelta(seconds=min(mark, 36000) / 10)
    if (end - ref).total_seconds() > 1800:
        end -= timedelta(hours=1)
    elif (ref - end).total_seconds() > 1800:
        end += timedelta(hours=1)
    return (end - utc_now).total_seconds()


@dataclass
class Inputs:
    spat: Spat | None = None
    spat_at_s: float | None = None
    fix: Fix | None = None
    fix_at_s: float | None = None

    def __post_init__(self) -> None:
        self.rejected: dict[str, int] = {}

    def on_v2x(self, payload: bytes, arrived_s: float) -> None:
        try:
            msg_id, inner = message_frame(payload)
            if msg_id == 19:
                self.spat, self.spat_at_s = decode_spat(inner), arrived_s
        except UperError:
            self.rejected["v2x"] = self.rejected.get("v2x", 0) + 1

    def on_gnss(self, payload: bytes, arrived_s: float) -> None:
        try:
            msg_id, inner = message_frame(payload)
            if msg_id == 20:
                self.fix, self.fix_at_s = decode_bsm_core(inner), arrived_s
        except UperError:
            self.rejected["gnss"] = self.rejected.get("gnss", 0) + 1


# ---- the bus ---------------------------------------------------------------------------

ENVELOPE = struct.Struct("<2sBQddH")
INPUTS = ("obu/v2x", "obu/gnss")
WARNING_KEY = "warner/warning"


def envelope(name: bytes, seq: int, created_s: float, deliver_at_s: float) -> bytes:
    return ENVELOPE.pack(b"RW", 1, seq, created_s, deliver_at_s, len(name)) + name


def parse_envelope(data: bytes | None) -> tuple[str, int, float, float] | None:
    """(publisher, seq, created_s, deliver_at_s), or None for an attachment that is not one."""
    if data is None or len(data) < ENVELOPE.size:
        return None
    magic, version, seq, created, deliver, n = ENVELOPE.unpack_from(data)
    if magic != b"RW" or version != 1 or len(data) != ENVELOPE.size + n:
        return None
    return data[ENVELOPE.size :].decode("utf-8", "replace"), seq, created, deliver


class Warner:
    """The node: session, liveliness token, heartbeat, inputs, the warning timer."""

    def __init__(self, approaches: list[Approach], period_s: float) -> None:
        env = os.environ
        self.prefix = env["RLRWS_KEY_PREFIX"]
        self.name = env.get("RLRWS_NODE_NAME", "rlrws-warner")
        self.lockstep = env["RLRWS_CLOCK"] == "lockstep"
        self.utc_epoch = datetime.fromisoformat(env["RLRWS_UTC_EPOCH"])
        self.epoch_unix_s = float(env.get("RLRWS_EPOCH_UNIX_S", "0"))
        self.approaches = approaches
        self.period_s = period_s
        self.inputs = Inputs()
        self.seqs: dict[str, int] = {}
        self.sent = 0
        self.sim_now_s = 0.0
        self.stop = threading.Event()
        self.cv = threading.Condition()
        self.arrivals: deque[tuple[str, str, int, float, bytes]] = deque()
        self.grants: list[dict] = []
        self.session = zenoh.open(loopback_config(env["RLRWS_ZENOH_CONFIG"]))

    # clock and sending

    def now_s(self) -> float:
        return self.sim_now_s if self.lockstep else time.time() - self.epoch_unix_s

    def put(self, suffix: str, payload: bytes, t_s: float) -> None:
        seq = self.seqs[suffix] = self.seqs.get(suffix, -1) + 1
        self.session.put(
            f"{self.prefix}/{suffix}",
            payload,
            attachment=envelope(self.name.encode(), seq, t_s, t_s),
        )

    def heartbeat(self) -> None:
        while not self.stop.wait(1.0):
            body = {"name": self.name, "state": "ok", "t_s": self.now_s(), "counters": {}}
            self.put(f"node/{self.name}/status", json.dumps(body).encode(), self.now_s())

    def warn(self, t_s: float) -> None:
        utc_now = self.utc_epoch + timedelta(seconds=t_s)
        started = time.perf_counter()
        body = warning(t_s, utc_now, self.inputs, self.approaches)
        body["solve_ms"] = (time.perf_counter() - started) * 1000.0  # the decision's own time
        self.put(WARNING_KEY, json.dumps(body, allow_nan=False).encode(), t_s)
        self.sent += 1

    # receiving

    def on_sample(self, sample: zenoh.Sample) -> None:
        key = str(sample.key_expr)[len(self.prefix) + 1 :]
        att = sample.attachment.to_bytes() if sample.attachment is not None else None
        env = parse_envelope(att)
        if env is None:
            return
        publisher, seq, _created, deliver = env
        with self.cv:
            self.arrivals.append((publisher, key, seq, deliver, sample.payload.to_bytes()))
            if not self.lockstep:
                self.cv.notify()

    def on_grant(self, sample: zenoh.Sample) -> None:
        grant = json.loads(sample.payload.to_bytes())
        if grant.get("to") is None or self.name in grant["to"]:
            with self.cv:
                self.grants.append(grant)
                self.cv.notify()

    def handle(self, key: str, payload: bytes, arrived_s: float) -> None:
        if key == "obu/v2x":
            self.inputs.on_v2x(payload, arrived_s)
        elif key == "obu/gnss":
            self.inputs.on_gnss(payload, arrived_s)

    def run(self) -> None:
        # keep every declaration referenced: Zenoh undeclares what is garbage collected
        declared = [
            self.session.declare_subscriber(f"{self.prefix}/{key}", self.on_sample)
            for key in INPUTS
        ]
        if self.lockstep:
            for key in ("@clock/grant", f"@clock/grant/{self.name}"):
                grants = self.session.declare_subscriber(f"{self.prefix}/{key}", self.on_grant)
                declared.append(grants)
        declared.append(
            self.session.liveliness().declare_token(f"{self.prefix}/node/{self.name}/alive")
        )
        threading.Thread(target=self.heartbeat, daemon=True).start()
        (self.run_lockstep if self.lockstep else self.run_realtime)()

    def run_realtime(self) -> None:
        next_s = math.ceil(self.now_s() / self.period_s) * self.period_s
        while not self.stop.is_set():
            with self.cv:
                self.cv.wait(max(0.0, min(next_s - self.now_s(), 0.05)))
                items = list(self.arrivals)
                self.arrivals.clear()
            for _pub, key, _seq, _deliver, payload in items:
                self.handle(key, payload, self.now_s())
            if self.now_s() >= next_s:
                self.warn(self.now_s())
                next_s = max(next_s + self.period_s, self.now_s())

    def run_lockstep(self) -> None:
        held: dict[tuple[str, str], deque] = {}
        released: dict[tuple[str, str], int] = {}
        due: list[tuple[float, str, str, int, bytes]] = []
        next_warn_s = 0.0
        last_seq, last_ack = -1, b""
        pending: dict | None = None
        while not self.stop.is_set():
            with self.cv:
                if not self.grants:
                    self.cv.wait(0.05)
                for publisher, key, seq, deliver, payload in self.arrivals:
                    held.setdefault((publisher, key), deque()).append((deliver, seq, payload))
                self.arrivals.clear()
                grants, self.grants = self.grants, []
            if grants:
                grant = max(grants, key=lambda g: g["seq"])
                if grant["seq"] <= last_seq:
                    if grant["seq"] == last_seq:  # our ack was lost: send it again
                        self.put(f"@clock/ack/{self.name}", last_ack, self.sim_now_s)
                    continue
                pending = grant
            elif pending is None:
                continue
            counts = pending["counts"]
            for ident in [i for i in held if i[0] not in counts]:
                del held[ident]  # foreign publisher
            waiting = False
            for publisher, per_key in counts.items():
                if publisher == self.name:
                    continue
                for key, need in per_key.items():
                    if key not in INPUTS:
                        continue
                    ident = (publisher, key)
                    queue = held.get(ident, deque())
                    while released.get(ident, 0) < need and queue:
                        deliver, seq, payload = queue.popleft()
                        heapq.heappush(due, (deliver, publisher, key, seq, payload))
                        released[ident] = released.get(ident, 0) + 1
                    waiting |= released.get(ident, 0) < need
            if waiting:
                continue  # counted messages still in flight: wait for them
            t_s = pending["t_s"]
            sent_before = self.sent
            first_sent = math.inf
            while True:
                msg_t = due[0][0] if due else math.inf
                if msg_t <= next_warn_s and msg_t <= t_s:
                    deliver, _pub, key, _seq, payload = heapq.heappop(due)
                    self.sim_now_s = max(self.sim_now_s, deliver)
                    self.handle(key, payload, self.sim_now_s)
                elif next_warn_s <= t_s:
                    self.sim_now_s = next_warn_s
                    self.warn(next_warn_s)
                    first_sent = min(first_sent, next_warn_s)
                    next_warn_s += self.period_s
                else:
                    break
            self.sim_now_s = max(self.sim_now_s, t_s)
            pending_times = [d[0] for d in due] + [q[0][0] for q in held.values() if q]
            ack = {
                "name": self.name,
                "seq": pending["seq"],
                "sent": {WARNING_KEY: self.sent} if self.sent else {},
                "next_event_s": min([next_warn_s, *pending_times]),
                "sent_min_deliver_at_s": first_sent if self.sent > sent_before else None,
                "subscriptions": list(INPUTS),
                "publishes": {WARNING_KEY: 0.0},
                "next_send_s": next_warn_s,
                "quiet": True,
            }
            last_seq, last_ack = pending["seq"], json.dumps(ack).encode()
            self.put(f"@clock/ack/{self.name}", last_ack, self.sim_now_s)
            pending = None


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--geometry", default=os.environ.get("RLRWS_GEOMETRY_FILE"))
    parser.add_argument("--period", type=float, default=0.5, help="warning period, seconds")
    args = parser.parse_args()
    if not args.geometry:
        parser.error("no --geometry and no RLRWS_GEOMETRY_FILE")
    warner = Warner(load_approaches(args.geometry), args.period)
    signal.signal(signal.SIGTERM, lambda *_: warner.stop.set())
    try:
        warner.run()
    finally:
        warner.session.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
