"""The reports' player of a run: what the driver saw at each moment, beside what SUMO knew.

`player.json`, beside the run's metrics.json, holds what the player of a report needs and no
more (a few kB, numbers rounded to what a screen shows): each warning the driver was shown,
in time order, with its value, the colour and diameter the warner gave it
(`rlrws.common.display.warning_cue`, in the warner: the player paints them and computes
none), its status, reason, advised acceleration and that advice in words; the ego's and the
lead's track, sampled every `TRACK_STEP_S`, and the signal's spans for the space-time
drawing. The run's report, the suite's and an acceptance plan's all read it
(`read_player`), so every report shows the same player of the same run.

A warning that gives no advice (its status not a solved one: no SPaT, stale inputs, past the
bar, invalid inputs; or colour "none") is stored with no colour and no diameter
(`NO_CUE`), whatever else it carries, so no report can paint it as a circle. "Hold" (a note
`hold` in the reason: the ego at rest before a red is asked to stay stopped) is said in words,
and never painted green.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from hil.sim.trajectory import TrajectoryRow
from hil.sim.warning import SOLVED_STATUSES, ReceivedWarning
from hil.writeup.figures import signal_spans
from hil.writeup.run_folder import PLAYER_FILE
from rlrws.common.display import GREEN, NO_COLOR, NO_CUE

PLAYER_SCHEMA = "rlrws-hil/player/1"
TRACK_STEP_S = 0.5
"""The space-time drawing's sampling of the trajectory (the run steps at 0.1 s): at a few
hundred pixels across a run of a minute or more, 0.5 s is finer than a pixel."""
_EPS_S = 1e-6
_TEXT_COLUMNS = frozenset({"reason", "advice", "flag"})
"""The warnings' columns held as indices into the data's `texts`."""

_NO_ADVICE_WORDS = {
    "no_spat": "no signal timing for this lane",
    "degraded": "inputs stale or lost",
    "passed": "past the stop bar",
    "invalid_input": "invalid inputs",
    "fallback": "the solver failed and no value is safe",
}


def is_hold(reason: str) -> bool:
    """Whether the reason carries the gate's `hold` note (`rlrws.core.gate`: at rest before a
    light that is not green, asked to stay stopped): notes are joined with "; "."""
    return any(note.strip().startswith("hold") for note in reason.split(";"))


def advised(w: ReceivedWarning) -> bool:
    """Whether `w` gives advice a display shows as a circle (`_cue`)."""
    return w.status in SOLVED_STATUSES and w.color != NO_COLOR


def advice_words(w: ReceivedWarning) -> str:
    """What the driver is advised, in words, beside its `flag`: why there is no advice, stay
    stopped (hold), brake, keep speed or the acceleration allowed."""
    if not advised(w):
        return _NO_ADVICE_WORDS.get(w.status, str(w.status))
    if is_hold(w.reason):
        return "stay stopped, the light is not green"
    accel = w.advised_accel_mps2
    if accel < 0.0:
        return f"brake at {-accel:.1f} m/s²"
    if accel > 0.0:
        return f"may accelerate at {accel:.1f} m/s²"
    return "keep your speed"


def flag(w: ReceivedWarning) -> str:
    """What a display says of `w` beside its circle: "no advice", "hold", or "" for advice."""
    if not advised(w):
        return "no advice"
    return "hold" if is_hold(w.reason) else ""


def _cue(w: ReceivedWarning) -> tuple[str, float]:
    """The colour and diameter the player paints: the warning's own, or none without advice,
    and none for a green hold (the gate raises a hold to yellow: a warner that sends a green
    one is wrong, and a hold is never shown green)."""
    if not advised(w) or (w.color == GREEN and is_hold(w.reason)):
        return NO_CUE.color, NO_CUE.diameter
    return w.color, round(w.diameter, 3)


def _track(rows: Sequence[TrajectoryRow]) -> dict[str, list[float | None]]:
    """The trajectory every TRACK_STEP_S (and its last row), columns rounded for the screen;
    `lead_x_m` empty for a run that never had a lead."""
    kept: list[TrajectoryRow] = []
    for row in rows:
        if not kept or row.t_s >= kept[-1].t_s + TRACK_STEP_S - _EPS_S:
            kept.append(row)
    if rows and kept[-1] is not rows[-1]:
        kept.append(rows[-1])
    lead = [None if r.lead_x_m is None else round(r.lead_x_m, 1) for r in kept]
    return {
        "t_s": [round(r.t_s, 2) for r in kept],
        "x_m": [round(r.x_m, 1) for r in kept],
        "v_mps": [round(r.v_mps, 1) for r in kept],
        "lead_x_m": lead if any(x is not None for x in lead) else [],
    }


def player_data(
    warnings: Sequence[ReceivedWarning], rows: Sequence[TrajectoryRow]
) -> dict[str, Any]:
    """The player's data of one run: its warnings (columns, in time order), the one it opens
    at (`start`), the track and the signal.
    The warnings' texts (reason, advice, flag) repeat from one warning to the next: each is
    an index into `texts`, which holds each text once."""
    ordered = sorted(warnings, key=lambda w: w.t_s)
    cues = [_cue(w) for w in ordered]
    texts: dict[str, int] = {}

    def text(value: str) -> int:
        return texts.setdefault(value, len(texts))

    columns = {
        "t_s": [round(w.t_s, 3) for w in ordered],
        "value": [round(w.value, 2) for w in ordered],
        "color": [color for color, _ in cues],
        "diameter": [diameter for _, diameter in cues],
        "status": [str(w.status) for w in ordered],
        "advised_accel_mps2": [round(w.advised_accel_mps2, 2) for w in ordered],
        "reason": [text(w.reason) for w in ordered],
        "advice": [text(advice_words(w)) for w in ordered],
        "flag": [text(flag(w)) for w in ordered],
    }
    return {
        "schema": PLAYER_SCHEMA,
        "start": _start(ordered),
        "warnings": columns,
        "texts": list(texts),
        "track": _track(rows),
        "signal": [
            [round(start, 2), round(end, 2), state] for start, end, state in signal_spans(rows)
        ],
    }


def _start(ordered: Sequence[ReceivedWarning]) -> int:
    """The warning a player opens at: the first of the strongest advice (a run's start is
    often its warner's no-advice while the first SPaT comes), 0 if none advises."""
    advising = [(-w.value, i) for i, w in enumerate(ordered) if advised(w)]
    return min(advising)[1] if advising else 0


def warning_rows(data: dict[str, Any]) -> list[dict[str, Any]]:
    """The player's warnings one dict each, with their texts: what a reader (or a test) of
    `player.json` compares with the run's warnings."""
    columns, texts = data["warnings"], data["texts"]
    return [
        {
            name: texts[column[i]] if name in _TEXT_COLUMNS else column[i]
            for name, column in columns.items()
        }
        for i in range(len(columns["t_s"]))
    ]


def write_player(
    run_dir: Path, warnings: Sequence[ReceivedWarning], rows: Sequence[TrajectoryRow]
) -> dict[str, Any]:
    """Write `player.json` in `run_dir`; returns its data."""
    data = player_data(warnings, rows)
    text = json.dumps(data, separators=(",", ":"), ensure_ascii=False, allow_nan=False)
    (run_dir / PLAYER_FILE).write_text(text + "\n", encoding="utf-8")
    return data


def read_player(run_dir: Path) -> dict[str, Any] | None:
    """The player's data of the run in `run_dir`; None when it has none (a run written up
    without its reader's files, or that did not run to the end); ValueError naming the file
    when it is not a player's data."""
    path = run_dir / PLAYER_FILE
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        return None
    except (OSError, ValueError) as err:
        raise ValueError(f"{path}: not a player's data: {err}") from None
    if not isinstance(data, dict) or data.get("schema") != PLAYER_SCHEMA:
        raise ValueError(f"{path}: not a player's data (schema is not {PLAYER_SCHEMA})")
    return data
