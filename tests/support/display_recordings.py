"""Recordings made for the display's tests with the project's recording writer
(`rlrws.bus.recorder.McapSink`): the driving warner's warnings as given, one a second, and the
ego's truth beside them, so that a test can seek the display to any one of them."""

from __future__ import annotations

from collections.abc import Sequence
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from rlrws.bus import keys, mcap_format
from rlrws.bus.envelope import Envelope
from rlrws.bus.recorder import McapSink
from rlrws.common.display import warning_cue
from rlrws.messages.heartbeat import Heartbeat
from rlrws.messages.truth import VehiclesTruth, VehicleTruth
from rlrws.messages.warning import WarningMessage

UTC_EPOCH = datetime(2026, 6, 15, 14, 30, tzinfo=UTC)


def warning(t_s: float, value: float, **fields: Any) -> WarningMessage:
    """A driving warning at `t_s` of `value`, coloured by `warning_cue` unless `fields` say
    otherwise (`status`, `reason`, `color`, ...)."""
    cue = warning_cue(value)
    body: dict[str, Any] = {
        "t_s": t_s,
        "value": value,
        "color": cue.color,
        "diameter": cue.diameter,
        "advised_accel_mps2": -0.05 * value,
        "status": "ok",
        "algorithm": "rlrws",
        "solver": "test",
        "solver_status": "ok",
        "solve_ms": 1.0,
        "spat_stamp_s": t_s,
        "reason": "ok",
        "inputs": {"spat": 0.05},
        **fields,
    }
    return WarningMessage.from_dict(body)


def _ego(t_s: float) -> VehiclesTruth:
    x_m = -300.0 + 10.0 * t_s
    ego = VehicleTruth(
        id="ego",
        role="ego",
        connected=True,
        lat_deg=44.74,
        lon_deg=-93.4,
        heading_deg=0.0,
        speed_mps=10.0,
        accel_mps2=0.0,
        lane_id="S2C_0",
        lane_pos_m=x_m + 900.0,
        x_m=x_m,
        length_m=5.0,
    )
    return VehiclesTruth(
        t_s=t_s, utc=UTC_EPOCH.isoformat(), ego_id="ego", ego=ego, lead=None, vehicles=(ego,)
    )


def write_warnings_recording(
    path: Path,
    warnings: Sequence[WarningMessage],
    heartbeats: Sequence[tuple[float, Heartbeat]] = (),
) -> Path:
    """A recording of `warnings` (on `warner/warning` from `rlrws-warner`, at their `t_s`),
    the ego's truth every 0.5 s from 0 to the last warning's time plus one second, and
    `heartbeats` (each at its time, on its node's status key)."""
    sink = McapSink(
        path,
        {
            "run_id": "display-test",
            "time_mode": "lockstep",
            "log_time": "delivery",
            "utc_epoch": UTC_EPOCH.isoformat(),
            "utc_epoch_ns": str(mcap_format.epoch_ns(UTC_EPOCH)),
        },
        mcap_format.epoch_ns(UTC_EPOCH),
    )
    end_s = max(w.t_s for w in warnings) + 1.0
    messages = [(w.t_s, "rlrws-warner", keys.WARNER_WARNING, w.to_json_bytes()) for w in warnings]
    messages += [
        (t, hb.name, keys.node_status(hb.name), hb.to_json_bytes()) for t, hb in heartbeats
    ]
    steps = int(end_s / 0.5) + 1
    messages += [
        (i * 0.5, "rig", keys.TRUTH_VEHICLES, _ego(i * 0.5).to_json_bytes()) for i in range(steps)
    ]
    for seq, (t_s, publisher, key, payload) in enumerate(sorted(messages)):
        sink.write(Envelope(publisher, seq, t_s, t_s, key), t_s, payload)
    sink.finish()
    return path
