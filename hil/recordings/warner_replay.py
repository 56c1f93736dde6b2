"""Replay of a recording into a warner: `rlrws-hil replay RECORDING.mcap`.

The recorded inputs of the warner under test (`obu/v2x`, `obu/gnss`, `can/*`, as they
reached it: every publisher but the warner itself) are put on a fresh bus at their recorded
delivery times (the MCAP log_time: the delivery time in a lockstep recording, the arrival
time in a realtime one), with `created_s` = that time and no link, to a warner process: a
registered one (`--warner NAME`, default: the recording's own warner settings when its run
folder has `config/rlrws-warner.toml`, else `rlrws`) or any command (`--warner-cmd`,
`hil.run.dut_command`). In lockstep the replay node grants time (`LockstepCoordinator`), so the
replay runs as fast as the warner computes and its decisions are a function of the
recording; in realtime the inputs go out on the wall clock.

The warner's decisions are matched with the recorded ones by decision time (to the
microsecond) and written up in the output folder: `replay.json` (`decisions` matched,
`max_abs_du`, `color_agreement`, `first_warning_shift_s` and the counts), `replay_diff.csv`
(one row per decision time of either side), `replay_warnings.jsonl` (the replayed decisions
in full) and `replay.png` (both warnings over time).

The replay's bus is authenticated as a rig run's is (`hil.run.hub`, docs/security.md): a hub
process of its own with fresh credentials, the access control of a table of the warner alone
driven by the replay node (`hil.run.participants.access_policy`, `Driver`: it puts the
recorded inputs, grants the time, hears the warnings); the warner and the replay node connect
with their own credentials, and nothing else may join. `replay.json`'s `bus_refused` counts
the handshakes the hub refused.
Replaying a lockstep rig recording into the same warner build gives `max_abs_du == 0` and
`color_agreement == 1.0`: every recorded run is a regression test for the next build.
"""

from __future__ import annotations

import contextlib
import dataclasses
import json
import math
import shutil
import struct
import threading
import time
import tomllib
import uuid
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from datetime import datetime
from pathlib import Path
from typing import Any, Literal

import tomli_w
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from mcap.exceptions import McapError
from mcap.reader import make_reader
from pydantic import BaseModel, ValidationError

from hil.run.dut_command import DEFAULT_DUT_TIMEOUT_S, DutSettings, command_warner
from hil.run.hub import RunCredentials, hub_process, hub_refusals
from hil.run.participants import (
    GEOMETRY_FILE,
    PARTICIPANTS,
    WARNER,
    WARNER_MODULE,
    WARNER_SCRIPT,
    Driver,
    Participant,
    settings_toml,
)
from hil.run.processes import (
    Launcher,
    ManagedProcess,
    ProcessDied,
    ProcessGroup,
    WarmStart,
    entry_point,
)
from hil.suite.progress import StepProgress, no_progress
from rlrws.app.settings import WarnerAppSettings
from rlrws.bus import keys
from rlrws.bus.config import BusSettings, free_port
from rlrws.bus.coordinator import LockstepCoordinator
from rlrws.bus.lockstep import LockstepError
from rlrws.bus.mcap_format import METADATA_NAME, raw_payload, raw_times
from rlrws.bus.node import Node, NodeSettings, Publisher
from rlrws.common.display import NO_COLOR
from rlrws.common.params import ColorBands
from rlrws.common.toml_text import loads_toml
from rlrws.messages.base import MessageError
from rlrws.messages.warning import WarningMessage

Mode = Literal["lockstep", "realtime"]
REPLAY_JSON = "replay.json"
DIFF_CSV = "replay_diff.csv"
FIGURE = "replay.png"
WARNINGS_JSONL = "replay_warnings.jsonl"
"""Every replayed decision as the warner published it (the recorded ones are in the MCAP)."""
REPLAY_NODE = "replay"
TIME_MATCH_S = 1e-6
"""Two decisions are the same decision when their times differ by less than this."""
ACK_TIMEOUT_S = 30.0


class ReplayError(RuntimeError):
    """A recording that cannot be replayed, or a replay that could not run to the end."""


class RecordingError(ReplayError, ValueError):
    """A recording that cannot be read or holds nothing to replay: bad input (the command's
    exit 2), where a replay that fails on its way is exit 1."""


def warner_setting(assignments: Sequence[str]) -> dict[str, Any]:
    """`KEY=VALUE` assignments of the warner process's settings as nested tables: a dotted
    KEY names a table's field (`spat_timing.lag_bound_s=1.2`), VALUE is a TOML value (a bare
    word is a string). ValueError naming the assignment that is not one; the result is
    validated with the rest of the settings (`WarnerAppSettings`)."""
    out: dict[str, Any] = {}
    for assignment in assignments:
        key, sep, text = assignment.partition("=")
        path = key.strip().split(".")
        if not sep or not all(path):
            raise ValueError(f"--warner-setting {assignment!r}: expected KEY=VALUE")
        if path[0] in ("node", "warner"):
            raise ValueError(f"--warner-setting {assignment!r}: {path[0]} is not set this way")
        try:
            value: Any = loads_toml(f"v = {text.strip()}")["v"]
        except tomllib.TOMLDecodeError:
            value = text.strip()
        table = out
        for part in path[:-1]:
            table = table.setdefault(part, {})
            if not isinstance(table, dict):
                raise ValueError(f"--warner-setting {assignment!r}: {part} is not a table")
        table[path[-1]] = value
    return out


@dataclass(frozen=True, slots=True)
class Recorded:
    """What a replay needs of a recording: the warner's inputs in delivery order, its
    decisions, the clock's UTC epoch and the time mode it ran in."""

    inputs: list[tuple[float, str, bytes]]
    warnings: list[WarningMessage]
    utc_epoch: datetime
    time_mode: str

    @property
    def input_keys(self) -> tuple[str, ...]:
        """The keys the inputs go out on, sorted."""
        return tuple(sorted({key for _, key, _ in self.inputs}))


def _is_input(key: str) -> bool:
    return key in (keys.OBU_V2X, keys.OBU_GNSS) or (
        key.startswith("can/") and "@" not in key and key.count("/") == 1
    )


def read_recording(path: Path, warner: str = WARNER) -> Recorded:
    """The inputs `warner` heard and its decisions; RecordingError naming the file and what
    is missing (no `rlrws` metadata, no inputs) or does not parse.

    An input's time is when the warner got it: in a lockstep recording its envelope's
    `deliver_at_s`, exactly as the float it was (the raw message carries it; the log time is
    the same rounded to the nanosecond, used for recordings without it), so a replay gives
    the warner the very same input ages to the last bit; in a realtime recording the log
    time, the arrival on the recorder's clock."""
    try:
        with path.open("rb") as stream:
            reader = make_reader(stream)
            meta = next(
                (m.metadata for m in reader.iter_metadata() if m.name == METADATA_NAME), None
            )
            if meta is None or "utc_epoch_ns" not in meta:
                raise RecordingError(f"{path}: no {METADATA_NAME!r} metadata with utc_epoch_ns")
            epoch_ns = int(meta["utc_epoch_ns"])
            delivery = meta.get("log_time") == "delivery"
            timed: list[tuple[float, str, str, int, bytes]] = []
            warnings: list[WarningMessage] = []
            for _schema, channel, message in reader.iter_messages(log_time_order=True):
                if not channel.topic.startswith("/raw/"):
                    continue
                publisher, _, key = channel.topic[len("/raw/") :].partition("/")
                if publisher == warner and key == keys.WARNER_WARNING:
                    warnings.append(WarningMessage.from_json(raw_payload(message.data)))
                elif publisher != warner and _is_input(key):
                    times = raw_times(message.data) if delivery else None
                    t_s = times[1] if times else (message.log_time - epoch_ns) / 1e9
                    timed.append((t_s, publisher, key, len(timed), raw_payload(message.data)))
    except OSError as err:
        raise RecordingError(f"cannot read recording {path}: {err.strerror or err}") from None
    except (ValueError, McapError, RecursionError, struct.error, EOFError) as err:
        raise RecordingError(f"{path}: not a replayable recording: {err}") from None
    if not timed:
        raise RecordingError(f"{path}: no warner inputs (obu/v2x, obu/gnss, can/*) recorded")
    # the lockstep order of deliveries: time, publisher, key, then as recorded
    inputs = [(t_s, key, data) for t_s, _pub, key, _n, data in sorted(timed, key=lambda m: m[:4])]
    return Recorded(
        inputs,
        warnings,
        datetime.fromisoformat(meta["utc_epoch"]),
        meta.get("time_mode", "lockstep"),
    )


def recorded_warner_settings(recording: Path) -> dict[str, Any] | None:
    """The `warner` table of the recording's run (its folder's config), if there is one."""
    config = recording.parent / "config" / f"{WARNER}.toml"
    if not config.is_file():
        return None
    return loads_toml(config.read_text()).get("warner")


@dataclass
class _Inbox:
    warnings: list[WarningMessage] = field(default_factory=list)
    malformed: int = 0
    lock: threading.Lock = field(default_factory=threading.Lock)

    def on_warning(self, payload: bytes, _meta: Any) -> None:
        try:
            message = WarningMessage.from_json(payload)
        except MessageError:
            self.malformed += 1
            return
        with self.lock:
            self.warnings.append(message)


def _warner_process(
    node: NodeSettings,
    cfg_dir: Path,
    warner: str | None,
    warner_cmd: str | None,
    recording: Path,
    overrides: Mapping[str, Any] | None = None,
) -> tuple[list[str], dict[str, str], WarmStart | None]:
    """argv and environment of the warner under replay, its config written to `cfg_dir`, and
    its warm start (none for a command); `overrides`: settings of the warner process
    (`WarnerAppSettings`, nested tables as `warner_setting` makes them) over its defaults."""
    cfg_dir.mkdir(parents=True, exist_ok=True)
    geometry = recording.parent / "config" / GEOMETRY_FILE
    if geometry.is_file():  # the run's intersection, for a DUT that reads RLRWS_GEOMETRY_FILE
        shutil.copyfile(geometry, cfg_dir / GEOMETRY_FILE)
    if warner_cmd is not None:
        dut = command_warner(warner_cmd)
        settings: BaseModel = DutSettings(node=node)
        assert dut.launch is not None
        (cfg_dir / f"{WARNER}.toml").write_text(tomli_w.dumps(settings_toml(settings)))
        return (*dut.launch(settings, cfg_dir), None)
    table = recorded_warner_settings(recording) if warner is None else None
    warner_table = table if table is not None else {"algorithm": warner or "rlrws"}
    try:
        settings = WarnerAppSettings.model_validate(
            {
                **(overrides or {}),
                "node": node.model_dump(exclude_unset=True),
                "warner": warner_table,
            }
        )
    except ValidationError as err:
        raise ReplayError(f"warner settings: {err}") from None
    path = cfg_dir / f"{WARNER}.toml"
    path.write_text(tomli_w.dumps(settings_toml(settings)))
    warm = WarmStart(WARNER_MODULE, (WARNER_SCRIPT, "--config", str(path)))
    return [*entry_point(WARNER_SCRIPT, WARNER_MODULE), "--config", str(path)], {}, warm


Publishers = dict[str, Publisher]


def _feed_lockstep(
    node: Node,
    coordinator: LockstepCoordinator,
    publishers: Publishers,
    rec: Recorded,
    procs: ProcessGroup,
    progress: StepProgress,
) -> None:
    """Each instant's inputs, then time up to it; the warner finishes the last decision."""
    inputs = rec.inputs
    end_s = max([inputs[-1][0], *(w.t_s for w in rec.warnings)])
    i = 0
    while i < len(inputs):
        t_s = inputs[i][0]
        while i < len(inputs) and inputs[i][0] == t_s:
            _, key, payload = inputs[i]
            publishers[key].put(payload, created_s=t_s)
            i += 1
        coordinator.advance_to(t_s, sync=False)
        if i % 200 == 0:
            procs.check()
            progress(t_s, end_s, "replaying")
    coordinator.advance_to(max(end_s, node.clock.now_s()), sync=True)
    progress(end_s, end_s, "")


def _feed_realtime(
    epoch_unix_s: float,
    publishers: Publishers,
    rec: Recorded,
    procs: ProcessGroup,
    progress: StepProgress,
) -> None:
    """Each input at its time on the wall clock, then until the last decision is due."""
    end_s = max([rec.inputs[-1][0], *(w.t_s for w in rec.warnings)])
    for n, (t_s, key, payload) in enumerate(rec.inputs):
        delay = epoch_unix_s + t_s - time.time()
        if delay > 0:
            time.sleep(delay)
        publishers[key].put(payload, created_s=t_s)
        if n % 200 == 0:
            procs.check()
            progress(t_s, end_s, "replaying")
    time.sleep(max(0.0, epoch_unix_s + end_s + 0.5 - time.time()))
    progress(end_s, end_s, "")


_WARNER_ENTRY = next(p for p in PARTICIPANTS if p.name == WARNER)


def _replayed_warner(warner_cmd: str | None, feeds: Sequence[str]) -> Participant:
    """The warner under replay as the one process of its table (its rights on the bus): the
    rig's warner entry or the command's, reading every key the recording feeds it too (a
    warner set to another CAN channel hears the channel recorded)."""
    base = command_warner(warner_cmd) if warner_cmd is not None else _WARNER_ENTRY
    return dataclasses.replace(base, reads=tuple(dict.fromkeys((*base.reads, *feeds))))


def replay(
    recording: Path,
    out_dir: Path,
    *,
    warner: str | None = None,
    warner_cmd: str | None = None,
    mode: Mode = "lockstep",
    dut_timeout_s: float = DEFAULT_DUT_TIMEOUT_S,
    warner_app: Mapping[str, Any] | None = None,
    progress: StepProgress = no_progress,
    launcher: Launcher | None = None,
) -> dict[str, Any]:
    """Replay `recording` into a warner and write the comparison to `out_dir`; returns the
    body of replay.json; `progress` is told how far the replay has come (recorded seconds of
    the recording's).
    `warner_app`: the warner process's settings to change (e.g.
    {"spat_timing": {"lag_bound_s": 1.2}}, `warner_setting`). `launcher`: the hub and a
    registered warner start as its forks (`hil.run.zygote`, `rlrws-hil replay`'s); a command
    is executed. ReplayError if the recording
    or the replay fails. The bus is the replay's own hub, authenticated (the module's
    docstring); its credentials are removed on every way out."""
    if warner is not None and warner_cmd is not None:
        raise ValueError("--warner and --warner-cmd exclude each other")
    if warner_app and warner_cmd is not None:
        raise ValueError("--warner-setting sets a registered warner's settings, not --warner-cmd's")
    rec = read_recording(Path(recording))
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    run_id = f"replay-{uuid.uuid4().hex[:8]}"
    port = free_port()
    feeds = rec.input_keys
    credentials = RunCredentials.write(
        (_replayed_warner(warner_cmd, feeds),), run_id, Driver(REPLAY_NODE, feeds)
    )
    hub = hub_process(run_id, port, credentials, out_dir / "logs", launcher)
    started = time.monotonic()
    try:
        hub.start()  # the warner and the replay node retry connecting while it starts
        bus = BusSettings(run_id=run_id, endpoints=[f"tcp/127.0.0.1:{port}"])
        session = _Session(bus, credentials, rec, mode)
        argv, env, warm = _warner_process(
            session.settings(WARNER), out_dir / "config", warner, warner_cmd, recording, warner_app
        )
        log = out_dir / "logs" / f"{WARNER}.log"
        warner_proc = ManagedProcess(WARNER, argv, log, env, warm, launcher)
        try:
            if warner_cmd is None:
                inbox, codes = session.run(
                    warner_proc, alive_s=60.0, ack_s=ACK_TIMEOUT_S, progress=progress
                )
            else:
                inbox, codes = session.run(
                    warner_proc, alive_s=dut_timeout_s, ack_s=dut_timeout_s, progress=progress
                )
        except ConnectionError:
            hub.check()  # a hub that died says why
            raise
    except (ProcessDied, LockstepError, ConnectionError) as err:
        raise ReplayError(f"replay of {recording} failed: {type(err).__name__}: {err}") from None
    finally:
        hub.stop()
        credentials.remove()
    bad = {n: c for n, c in codes.items() if c not in (0, None)}
    if bad:
        raise ReplayError(f"replay of {recording}: the warner exited with {bad}")
    body = compare(rec.warnings, inbox.warnings)
    body.update(
        recording=str(recording),
        mode=mode,
        recorded_mode=rec.time_mode,
        warner=warner_cmd if warner_cmd is not None else (warner or "recorded settings"),
        inputs=len(rec.inputs),
        malformed_warnings=inbox.malformed,
        bus_refused=hub_refusals(hub),
        wall_s=round(time.monotonic() - started, 3),
    )
    write_outputs(out_dir, body, rec.warnings, inbox.warnings)
    return body


@dataclass
class _Session:
    """The replay's side of its bus: the replay node, connected as `REPLAY_NODE` with its
    credentials, publishing the recorded inputs to the warner process and hearing its
    warnings (lockstep: granting its time)."""

    bus: BusSettings
    credentials: RunCredentials
    rec: Recorded
    mode: Mode
    epoch_unix_s: float = field(init=False)

    def __post_init__(self) -> None:
        # realtime: t = 0 once the warner has had time to start
        self.epoch_unix_s = time.time() + 3.0 if self.mode == "realtime" else 0.0

    def settings(self, name: str) -> NodeSettings:
        """The node settings of the process called `name` on the replay's bus."""
        bus = self.bus.model_copy(update={"credentials_file": self.credentials.files[name]})
        return NodeSettings(
            name=name,
            bus=bus,
            time_mode=self.mode,
            utc_epoch=self.rec.utc_epoch,
            epoch_unix_s=self.epoch_unix_s,
        )

    def run(
        self, warner: ManagedProcess, *, alive_s: float, ack_s: float, progress: StepProgress
    ) -> tuple[_Inbox, dict[str, int | None]]:
        """Start `warner`, feed it the recording, stop it: its warnings and exit code
        (lockstep: it must be alive within `alive_s` and ack each grant within `ack_s`)."""
        rec = self.rec
        node = Node(self.settings(REPLAY_NODE))
        inbox = _Inbox()
        procs = ProcessGroup()
        coordinator = None
        thread = None
        try:
            node.subscribe(keys.WARNER_WARNING, inbox.on_warning, sends=False)
            publishers = {key: node.publisher(key) for key in rec.input_keys}
            if self.mode == "lockstep":
                coordinator = LockstepCoordinator(node, (WARNER,), ack_timeout_s=ack_s)
            procs.start(warner)
            if coordinator is not None:
                _wait_alive(coordinator, procs, alive_s)
                _feed_lockstep(node, coordinator, publishers, rec, procs, progress)
            else:
                thread = threading.Thread(target=node.run, name="replay-node", daemon=True)
                thread.start()
                _feed_realtime(self.epoch_unix_s, publishers, rec, procs, progress)
        finally:
            codes = procs.stop()
            if coordinator is not None:
                coordinator.close()
            node.stop()
            if thread is not None:
                thread.join(3.0)
            node.close()
        return inbox, codes


def _wait_alive(coordinator: LockstepCoordinator, procs: ProcessGroup, timeout_s: float) -> None:
    deadline = time.monotonic() + timeout_s
    while True:
        procs.check()
        try:
            coordinator.wait_ready(timeout_s=0.5)
            return
        except LockstepError:
            if time.monotonic() > deadline:
                raise LockstepError(f"{WARNER} not alive {timeout_s} s after its start") from None


def _first_warning_s(warnings: Sequence[WarningMessage]) -> float | None:
    yellow_from = ColorBands().yellow_from
    return next((w.t_s for w in warnings if w.color != NO_COLOR and w.value >= yellow_from), None)


def _key(t_s: float) -> int:
    return round(t_s / TIME_MATCH_S)


def compare(
    recorded: Sequence[WarningMessage], replayed: Sequence[WarningMessage]
) -> dict[str, Any]:
    """The decisions matched by time and how they differ (replay.json's numbers)."""
    mine = {_key(w.t_s): w for w in replayed}
    pairs = [(w, mine[_key(w.t_s)]) for w in recorded if _key(w.t_s) in mine]
    du = [abs(a.value - b.value) for a, b in pairs]
    first_rec, first_rep = _first_warning_s(recorded), _first_warning_s(replayed)
    return {
        "decisions": len(pairs),
        "recorded_decisions": len(recorded),
        "replayed_decisions": len(replayed),
        "max_abs_du": max(du) if du else None,
        "color_agreement": (
            sum(a.color == b.color for a, b in pairs) / len(pairs) if pairs else None
        ),
        "status_agreement": (
            sum(a.status == b.status for a, b in pairs) / len(pairs) if pairs else None
        ),
        "first_warning_recorded_s": first_rec,
        "first_warning_replayed_s": first_rep,
        "first_warning_shift_s": (
            None if first_rec is None or first_rep is None else first_rep - first_rec
        ),
    }


def _num(value: float | None) -> str:
    return "" if value is None or not math.isfinite(value) else f"{value:.6f}"


def write_outputs(
    out_dir: Path,
    body: dict[str, Any],
    recorded: Sequence[WarningMessage],
    replayed: Sequence[WarningMessage],
) -> None:
    """replay.json, the per-decision diff CSV and the figure."""
    (out_dir / REPLAY_JSON).write_text(json.dumps(body, indent=1, sort_keys=True) + "\n")
    rec = {_key(w.t_s): w for w in recorded}
    rep = {_key(w.t_s): w for w in replayed}
    lines = [
        "t_s,u_recorded,u_replayed,du,color_recorded,color_replayed,status_recorded,status_replayed"
    ]
    for k in sorted(rec.keys() | rep.keys()):
        a, b = rec.get(k), rep.get(k)
        du = None if a is None or b is None else b.value - a.value
        lines.append(
            ",".join(
                [
                    _num(k * TIME_MATCH_S),
                    _num(a.value if a else None),
                    _num(b.value if b else None),
                    "" if du is None else f"{du:.6g}",
                    a.color if a else "",
                    b.color if b else "",
                    str(a.status) if a else "",
                    str(b.status) if b else "",
                ]
            )
        )
    (out_dir / DIFF_CSV).write_text("\n".join(lines) + "\n")
    with (out_dir / WARNINGS_JSONL).open("w") as handle:
        for w in replayed:
            handle.write(w.to_json_bytes().decode() + "\n")
    fig = Figure(figsize=(8, 3.5))
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    for series, label, style in ((recorded, "recorded", "-"), (replayed, "replayed", "--")):
        ax.step(
            [w.t_s for w in series], [w.value for w in series], style, where="post", label=label
        )
    ax.set_xlabel("t [s]")
    ax.set_ylabel("warning u")
    ax.set_title(
        f"replay: {body['decisions']} decisions, max |du| {body['max_abs_du']}, "
        f"colour agreement {body['color_agreement']}"
    )
    ax.legend()
    fig.tight_layout()
    with contextlib.suppress(OSError):
        (out_dir / FIGURE).unlink()
    fig.savefig(out_dir / FIGURE, dpi=100)
