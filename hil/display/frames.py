"""What the pages are sent: each bus message of a run turned into one JSON frame (docs/display.md,
"Frames"), the same for a live run and a replayed recording.

The frames are built from the project's message models (`rlrws.messages`: a sample that does
not parse is counted and gives no frame) and its J2735 decoding (`rlrws.j2735`: the SPaT's
phase and countdown of the ego's signal group, as the warner reads them). The pages paint a
frame and decide nothing: the colour and diameter of a warning are the message's own
(`rlrws.common.display.warning_cue`, applied in the warner), and the rules of what a display
may show are applied here, once (`driver_cue`): a warning that gives no advice is never
painted, and neither a flagged warning nor a hold at a red is ever painted green.
"""

from __future__ import annotations

import logging
from collections.abc import Iterator
from dataclasses import dataclass, field
from datetime import datetime, timedelta
from typing import Any

from hil.run.display_process import DISPLAY_READS
from rlrws.bus import keys
from rlrws.common.display import GREEN, NO_COLOR
from rlrws.common.types import WarningStatus
from rlrws.j2735.errors import DecodeError
from rlrws.j2735.frame import decode_raw
from rlrws.j2735.messages import Spat
from rlrws.j2735.timing import movement_timing, spat_reference
from rlrws.j2735.typed_codec import message_from_raw
from rlrws.messages.base import MessageError
from rlrws.messages.heartbeat import Heartbeat
from rlrws.messages.truth import SignalTruth, VehiclesTruth
from rlrws.messages.warning import WarningMessage

Frame = dict[str, Any]
log = logging.getLogger(__name__)

DRIVING_WARNER_KEY = keys.WARNER_WARNING
SHADOW_ROOT = "shadow/"
READS = DISPLAY_READS
"""The keys a display reads: its rights on a run's bus (`hil.run.display_process`)."""

FAULT_COUNTERS = ("faulted", "withheld", "lost", "duplicated", "reordered", "corrupted")
"""The ends of the heartbeat counters that count what a fault did (`spat.faulted`,
`spat.withheld`, a link's `lost`): one that grew since the node's last heartbeat is an active
fault."""
DROP_PREFIXES = ("lost.", "replaced.")
"""A node's drops per key (`rlrws.bus.node.Node.dropped`: `lost.<key>`, `replaced.<key>`)."""
NO_CUE: dict[str, Any] = {"color": NO_COLOR, "diameter": 0.0}

HEADLINES = {
    WarningStatus.NO_SPAT: "NO ADVICE: no signal timing",
    WarningStatus.DEGRADED: "NO ADVICE: inputs stale",
    WarningStatus.INVALID_INPUT: "NO ADVICE: invalid input",
    WarningStatus.PASSED: "PAST THE STOP BAR",
    WarningStatus.FALLBACK: "FALLBACK: the warner's safe side",
}
"""The words of each flagged status (anything but `ok`: `rlrws.common.types.WarningStatus`)."""
BAND_HEADLINES = {
    "green": "No stop needed",
    "yellow": "Prepare to stop",
    "red": "STOP at the bar",
}
HOLD_HEADLINE = "HOLD: stay stopped at the red"


def is_hold(reason: str) -> bool:
    """Whether a warning's reason says the ego is held at rest before a red (the gate's
    `hold` note, `rlrws.core.gate`: "ok; hold", or a reason starting with it)."""
    return any(part.strip().startswith("hold") for part in reason.split(";"))


def driver_cue(warning: WarningMessage) -> dict[str, Any]:
    """The colour and diameter the driver's circle is painted with: the warning's own, or no
    circle at all where the display must not show one: a status but `ok` and `fallback`
    (no SPaT, degraded, passed, invalid input: no advice), colour `none`, and a green on a
    flagged warning or a hold (never a green circle for those)."""
    status = warning.status
    if warning.color == NO_COLOR or status not in (WarningStatus.OK, WarningStatus.FALLBACK):
        return dict(NO_CUE)
    if warning.color == GREEN and (status != WarningStatus.OK or is_hold(warning.reason)):
        return dict(NO_CUE)
    return {"color": warning.color, "diameter": warning.diameter}


def kind_of(warning: WarningMessage) -> str:
    """How the page styles a warning: `advice`, `hold`, or the flagged status itself."""
    if warning.status == WarningStatus.OK:
        return "hold" if is_hold(warning.reason) else "advice"
    return str(warning.status)


def action_words(warning: WarningMessage) -> str:
    """The advised action in words, from the warning's advised acceleration."""
    if kind_of(warning) == "hold":
        return "keep the brake on until the light turns green"
    if warning.status not in (WarningStatus.OK, WarningStatus.FALLBACK):
        return "drive by the signal: the warner gives no advice"
    accel = warning.advised_accel_mps2
    if accel < -0.05:
        strength = "brake hard" if accel <= -3.0 else "brake" if accel <= -1.0 else "ease off"
        return f"{strength} ({accel:.1f} m/s²)"
    if accel > 0.05:
        return f"you may speed up (+{accel:.1f} m/s²)"
    return "keep your speed"


def warning_frame(warning: WarningMessage, publisher: str, suffix: str) -> Frame:
    """The frame of one warning of the driving warner or of a shadow (`driving` False)."""
    kind = kind_of(warning)
    headline = (
        HOLD_HEADLINE
        if kind == "hold"
        else BAND_HEADLINES.get(warning.color, "")
        if warning.status == WarningStatus.OK
        else HEADLINES.get(WarningStatus(warning.status), str(warning.status))
    )
    return {
        "type": "warning",
        "t_s": warning.t_s,
        "publisher": publisher,
        "driving": suffix == DRIVING_WARNER_KEY,
        "cue": driver_cue(warning),
        "value": warning.value,
        "status": str(warning.status),
        "kind": kind,
        "headline": headline,
        "action": action_words(warning),
        "reason": warning.reason,
        "advised_accel_mps2": warning.advised_accel_mps2,
        "algorithm": warning.algorithm,
        "spat_age_s": warning.inputs.get("spat"),
    }


@dataclass(slots=True)
class _NodeSeen:
    state: str
    ready: bool
    counters: dict[str, Any]


@dataclass
class FrameBuilder:
    """Turns a run's messages, in the order they came, into frames; holds what a frame needs
    of earlier messages (the run clock's UTC epoch, the ego's signal group, each node's last
    heartbeat). `utc_epoch`: the run clock's t = 0 if known (a recording's metadata), else
    taken from the first truth (its `utc` minus its `t_s`)."""

    utc_epoch: datetime | None = None
    rejected: int = 0
    signal_group: int | None = None
    t_s: float = 0.0
    _nodes: dict[str, _NodeSeen] = field(default_factory=dict)
    _faults: dict[str, float] = field(default_factory=dict)

    def frames(self, suffix: str, publisher: str, payload: bytes, created_s: float) -> list[Frame]:
        """The frames of one message on `suffix` from `publisher` (none for a message that
        does not parse: counted in `rejected`)."""
        try:
            return list(self._frames(suffix, publisher, payload, created_s))
        except (MessageError, DecodeError, ValueError):
            self.rejected += 1
            return []
        except Exception:  # noqa: BLE001 - a decoder bug must not stop the display
            if not self.rejected:
                log.exception("a message on %s from %s gives no frame", suffix, publisher)
            self.rejected += 1
            return []

    def _frames(
        self, suffix: str, publisher: str, payload: bytes, created_s: float
    ) -> Iterator[Frame]:
        if suffix == DRIVING_WARNER_KEY or (
            suffix.startswith(SHADOW_ROOT) and suffix.endswith("/warning")
        ):
            warning = WarningMessage.from_json(payload)
            self.t_s = max(self.t_s, warning.t_s)
            yield warning_frame(warning, publisher, suffix)
            if suffix == DRIVING_WARNER_KEY:
                group = warning.diagnostics.get("signal_group")
                if isinstance(group, int):
                    self.signal_group = group
                yield self._link(warning)
        elif suffix == keys.TRUTH_SIGNAL:
            yield self._signal(SignalTruth.from_json(payload))
        elif suffix == keys.TRUTH_VEHICLES:
            yield self._vehicles(VehiclesTruth.from_json(payload))
        elif suffix == keys.OBU_V2X:
            frame = self._spat(payload, created_s)
            if frame is not None:
                yield frame
        elif suffix.startswith("node/"):
            yield from self._heartbeat(Heartbeat.from_json(payload))

    def _signal(self, truth: SignalTruth) -> Frame:
        self._epoch_from(truth.utc, truth.t_s)
        self.t_s = max(self.t_s, truth.t_s)
        group = truth.signal_groups.get(truth.ego_signal_group)
        if self.signal_group is None:
            self.signal_group = truth.ego_signal_group
        return {
            "type": "signal",
            "t_s": truth.t_s,
            "state": None if group is None else str(group.state),
            "end_s": None if group is None else group.likely_end_s,
        }

    def _vehicles(self, truth: VehiclesTruth) -> Frame:
        self._epoch_from(truth.utc, truth.t_s)
        self.t_s = max(self.t_s, truth.t_s)
        ego = truth.ego
        lead: dict[str, Any] | None = None
        if truth.lead is not None and ego is not None and ego.x_m is not None:
            lead_x = next((v.x_m for v in truth.vehicles if v.id == truth.lead.id), None)
            lead = {
                # the lead's front bumper on the ego's approach; off it, the gap ahead
                "x_m": lead_x if lead_x is not None else ego.x_m + truth.lead.gap_m,
                "v_mps": truth.lead.speed_mps,
                "gap_m": truth.lead.gap_m,
            }
        return {
            "type": "truth",
            "t_s": truth.t_s,
            "ego": None
            if ego is None
            else {"x_m": ego.x_m, "v_mps": ego.speed_mps, "a_mps2": ego.accel_mps2},
            "lead": lead,
        }

    def _epoch_from(self, utc: str, t_s: float) -> None:
        if self.utc_epoch is None:
            self.utc_epoch = datetime.fromisoformat(utc) - timedelta(seconds=t_s)

    def _spat(self, payload: bytes, created_s: float) -> Frame | None:
        """The ego's signal group in a SPaT relayed by the OBU (other frames: None), its end
        times on the run clock as the warner reads them (`rlrws.j2735.timing`)."""
        raw = decode_raw(payload)
        if raw.type_name != "SPAT" or self.utc_epoch is None or self.signal_group is None:
            return None
        spat = message_from_raw(raw.type_name, raw.value)
        if not isinstance(spat, Spat) or not spat.intersections:
            return None
        epoch = self.utc_epoch
        intersection = spat.intersections[0].id
        ref = spat_reference(spat, intersection, epoch + timedelta(seconds=created_s))
        timing = (
            None
            if ref is None
            else movement_timing(
                spat,
                intersection,
                self.signal_group,
                ref.utc,
                lambda utc: (utc - epoch).total_seconds(),
                created_s,
            )
        )
        if timing is None or not timing.events:
            return {"type": "spat", "t_s": created_s, "phase": None, "countdown_s": None}
        now = timing.events[0]
        end_s = now.end_s()
        return {
            "type": "spat",
            "t_s": created_s,
            "phase": str(now.phase),
            "countdown_s": None if end_s is None else max(0.0, end_s - created_s),
            "no_green": timing.no_green,
        }

    def _link(self, warning: WarningMessage) -> Frame:
        """The link statistics and active faults beside a driving warning: the age of the
        SPaT it used (its true age, `inputs.spat`), the nodes' drops and what faults did."""
        drops = {
            f"{name} {counter}": count
            for name, seen in sorted(self._nodes.items())
            for counter, count in sorted(seen.counters.items())
            if counter.startswith(DROP_PREFIXES) and isinstance(count, int) and count > 0
        }
        return {
            "type": "link",
            "t_s": warning.t_s,
            "spat_age_s": warning.inputs.get("spat"),
            "input_ages_s": dict(warning.inputs),
            "drops": drops,
            "faults": sorted(self._faults),
        }

    def _heartbeat(self, beat: Heartbeat) -> Iterator[Frame]:
        seen = self._nodes.get(beat.name)
        previous = {} if seen is None else seen.counters
        for counter, count in beat.counters.items():
            if counter.endswith(FAULT_COUNTERS) and isinstance(count, int | float):
                name = f"{beat.name}: {counter}"
                if count > previous.get(counter, 0):
                    self._faults[name] = self.t_s
                elif name in self._faults:
                    del self._faults[name]
        self._nodes[beat.name] = _NodeSeen(beat.state, beat.ready, dict(beat.counters))
        changed = seen is None or (seen.state, seen.ready) != (beat.state, beat.ready)
        if changed or beat.state != "ok":
            yield node_frame(beat.name, beat.state, beat.ready, beat.reason)

    def node_frame(self, name: str) -> Frame | None:
        """The frame of the last heartbeat of node `name` (None: none came)."""
        seen = self._nodes.get(name)
        return None if seen is None else node_frame(name, seen.state, seen.ready, None)


def node_frame(name: str, state: str, ready: bool, reason: str | None) -> Frame:
    """A node's state for the pages: its heartbeat's (`starting`, `ok`, `degraded`,
    `stopping`), or `silent` (a live display heard none for a while: killed, or frozen)."""
    return {"type": "node", "name": name, "state": state, "ready": ready, "reason": reason}
