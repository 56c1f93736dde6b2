"""The recorder: every message under a run's prefix, written to MCAP.

Each (publisher, key) gets a raw channel, `/raw/<publisher>/<key>`: the payload as sent, in
the layout of `rlrws.bus.mcap_format` (registered `json` encoding, `jsonschema` schema, the
payload as base64). When the recording ends, `rlrws.bus.recording_views` adds the decoded view
of every channel (`/<publisher>/<key>`, with a schema every message is valid against) and
the GNSS fixes of the BSMs as `foxglove.LocationFix` (`/fix/<vehicle>`), so the file opens in
Foxglove or Lichtblick as it is. Decoding after the recording keeps it off the run's CPU.

Times are UTC nanoseconds (time = utc_epoch + t on the run clock): publish_time = the
emitter's created_s, log_time = the delivery time (the recorder's clock when it handles the
message: exactly deliver_at_s in lockstep, the real arrival in realtime). The `rlrws` metadata
record gives run_id, time_mode (the run's), log_time and utc_epoch.

A lockstep run can be recorded two ways. As an ordinary participant (`--lockstep`, name
`recorder` unless told otherwise) the rig lists it among the participants and the barrier
waits for it at every round. As an observer (`--observe`, what the rig does) it stays out of
the barrier, so writing never slows the run down, and stamps each message's log_time with its
envelope's `deliver_at_s`, which in lockstep is exactly when it was delivered; it writes in
arrival order (MCAP readers order by log_time). Heartbeats (`node/...`) are stamped (log and
publish time) where the run is when they come: the recorder's clock, or observing, the latest
delivery time it has recorded; not at their own times, which for the hub (no lockstep
participant, on the wall clock) would put a 70 s run's timeline across 57 years. Their
payloads keep what the node said (its `t_s`, `wall_unix_s`). The lockstep
protocol's own grants and acks (`@clock/...`, 30 % of a lockstep run's messages, out of reach
of the `**` subscription) are recorded the same way with `--with-clock`, for debugging the
protocol.

    rlrws-record --run-id RUN --endpoint tcp/127.0.0.1:7447 --out run.mcap [--lockstep|--observe]
                 [--with-clock] [--raw-only] [--foxglove [PORT]]
    rlrws-record --config recorder.json      # RecorderSettings
    rlrws-record --decode-from raw.mcap --out decoded.mcap
    rlrws-record --export-can drive.blf --from run.mcap   # its CAN frames, python-can's writers

`--raw-only` (`decode = false` in a config file, as the rig runs it) leaves the decoded
channels out, so the recorder exits at once when stopped; the rig adds them to
`recording.mcap` once every process has exited if its user asked (`rlrws-hil run --decode`),
else they are added on first use. `--decode-from` adds them to any recording (`--out` may be
the input: it is replaced only once the new file is complete).

`--foxglove [PORT]` (`foxglove` in a config file, as the rig writes it for `rlrws-hil run
--foxglove`) also serves the views live to Foxglove on ws://127.0.0.1:PORT while recording
(`rlrws.bus.foxglove_live`): each message as written goes through the decoding of the views,
which costs the recorder's CPU, hence only when asked. The file is the same with or without it.
"""

from __future__ import annotations

import argparse
import json
import logging
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal, NoReturn

from mcap.exceptions import McapError
from mcap.writer import CompressionType, Writer
from pydantic import ConfigDict, Field, ValidationError

from rlrws.bus import keys, mcap_format
from rlrws.bus.config import BusSettings, SettingsFileError, load_settings_file
from rlrws.bus.envelope import Envelope
from rlrws.bus.foxglove_settings import DEFAULT_PORT, FoxgloveSettings, LiveViewError
from rlrws.bus.mcap_format import ChannelMessage
from rlrws.bus.node import Node, NodeSettings
from rlrws.bus.process_exit import exit_after
from rlrws.common.input_errors import OneLineParser
from rlrws.common.settings_file import StrictNumbers

if TYPE_CHECKING:
    from rlrws.bus.foxglove_live import LiveViews

log = logging.getLogger(__name__)
CHUNK_BYTES = 64 * 1024  # a killed recorder loses at most about this much
LINGER_S = 0.1
"""After a stop, the recorder records on until nothing came for this long."""


class RecorderSettings(StrictNumbers):
    """The recorder's settings file: its node and the output file."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    node: NodeSettings
    out: Path
    log_time: Literal["clock", "delivery"] = Field(
        "clock",
        description="log_time from the recorder's clock on handling, or from the envelope's "
        "deliver_at_s (observing a lockstep run from outside its barrier)",
    )
    decode: bool = Field(
        True,
        description="add the decoded channels and GNSS fixes when the recording ends; off: "
        "raw channels only, for whoever adds them afterwards (`--decode-from`, on first use)",
    )
    record_clock: bool = Field(
        False,
        description="also record the lockstep grants and acks (`@clock/**`): for debugging "
        "the protocol; a third of a lockstep run's messages",
    )
    foxglove: FoxgloveSettings | None = Field(
        None,
        description="serve the recording's views live to Foxglove from this WebSocket server "
        "(`rlrws.bus.foxglove_live`); none by default: decoding every message live costs the "
        "recorder's CPU",
    )

    @property
    def run_time_mode(self) -> str:
        """The run's time mode: an observer (log_time = delivery) records a lockstep run
        while its own node runs on the wall clock."""
        return "lockstep" if self.log_time == "delivery" else self.node.time_mode


class McapSink:
    """The MCAP file of a recording as it is made: a raw channel per (publisher, key)."""

    def __init__(self, out: Path, metadata: dict[str, str], epoch_ns: int) -> None:
        self._file = out.open("wb")
        self._writer = Writer(self._file, chunk_size=CHUNK_BYTES, compression=CompressionType.ZSTD)
        self._writer.start(profile="", library="rlrws-record")
        self._writer.add_metadata(mcap_format.METADATA_NAME, metadata)
        self._schema_id = self._writer.register_schema(
            mcap_format.RAW_SCHEMA_NAME,
            mcap_format.SCHEMA_ENCODING,
            json.dumps(mcap_format.RAW_SCHEMA).encode(),
        )
        self._epoch_ns = epoch_ns
        self._channels: dict[tuple[str, str], int] = {}
        self.clamped = 0
        self._finished = False

    def _channel_id(self, publisher: str, key: str) -> int:
        channel = self._channels.get((publisher, key))
        if channel is None:
            channel = self._channels[(publisher, key)] = self._writer.register_channel(
                mcap_format.raw_topic(publisher, key),
                mcap_format.MESSAGE_ENCODING,
                self._schema_id,
                {"publisher": publisher, "key": key},
            )
        return channel

    def _ns(self, t_s: float) -> int:
        ns = self._epoch_ns + round(t_s * 1e9)
        if ns < 0:
            self.clamped += 1
            return 0
        return ns

    def write(
        self, meta: Envelope, delivered_s: float, payload: bytes, published_s: float | None = None
    ) -> ChannelMessage:
        """One message, raw, at its delivery (log) and creation (publish, or `published_s`)
        times; returns it as written (the live view decodes exactly that)."""
        message = ChannelMessage(
            self._ns(delivered_s),
            self._ns(meta.created_s if published_s is None else published_s),
            meta.seq & 0xFFFFFFFF,
            mcap_format.raw_message(payload, meta.created_s, meta.deliver_at_s),
        )
        self._writer.add_message(
            self._channel_id(meta.publisher, meta.key),
            message.log_ns,
            message.data,
            message.publish_ns,
            message.sequence,
        )
        return message

    def finish(self) -> None:
        """Write the MCAP summary and close the file (idempotent)."""
        if self._finished:
            return
        self._finished = True
        self._writer.finish()
        self._file.close()


class Recorder:
    """A node that subscribes to everything of its run and writes it to an MCAP file."""

    def __init__(self, settings: RecorderSettings) -> None:
        self.settings = settings
        self.node = Node(settings.node)
        utc_epoch = self.node.clock.utc_epoch
        epoch_ns = mcap_format.epoch_ns(utc_epoch)
        self.live = _live_views(settings, epoch_ns)
        self.sink = McapSink(
            settings.out,
            {
                "run_id": settings.node.bus.run_id,
                "time_mode": settings.run_time_mode,
                "log_time": settings.log_time,
                "utc_epoch": utc_epoch.isoformat(),
                "utc_epoch_ns": str(epoch_ns),
                "time_unit": "ns since the Unix epoch (UTC); run clock t = time - utc_epoch",
            },
            epoch_ns,
        )
        self.recorded = 0
        self._reached_s = 0.0
        """The latest delivery time recorded (observing: how far the run has come)."""
        # observing a lockstep run, log_time is the envelope's: nothing to react to on time
        self.node.batch_arrivals = settings.log_time == "delivery"
        self.node.subscribe("**", self._on_message)
        if settings.record_clock:
            self.node.subscribe(keys.CLOCK_ALL, self._on_message)

    def run(self) -> None:
        """Record until SIGTERM/SIGINT or `stop()` and what is in flight has come, then finish
        the file (with its decoded channels, if `decode`)."""
        try:
            self.node.run(linger_s=LINGER_S)
        finally:
            self.finish()
        if self.settings.decode:
            # imported here: the decoders (J2735, python-can, cantools) would slow the start
            from rlrws.bus.recording_views import add_decoded_channels

            add_decoded_channels(self.settings.out)

    def stop(self) -> None:
        self.node.stop()

    def finish(self) -> None:
        """Write the MCAP summary and close the file, stop the live view (idempotent)."""
        self.sink.finish()
        if self.live is not None:
            self.live.close()

    def _on_message(self, payload: bytes, meta: Envelope) -> None:
        observing = self.settings.log_time == "delivery"
        if meta.key.startswith(keys.NODE_PREFIX):
            # a heartbeat is stamped where the run is when it comes: the hub is no lockstep
            # participant, its clock is the wall's, and a run of 70 s would span 57 years
            at_s = self._reached_s if observing else self.node.clock.now_s()
            message = self.sink.write(meta, at_s, payload, published_s=at_s)
        else:
            delivered_s = meta.deliver_at_s if observing else self.node.clock.now_s()
            self._reached_s = max(self._reached_s, delivered_s)
            message = self.sink.write(meta, delivered_s, payload)
        if self.live is not None:
            self._show(self.live, meta, message)
        self.recorded += 1
        if self.recorded % 1000 == 0:
            self.node.status("ok", recorded=self.recorded)

    def _show(self, live: LiveViews, meta: Envelope, message: ChannelMessage) -> None:
        """A message to the live view; a failure there ends the live view, never the
        recording."""
        try:
            live.log(meta.publisher, meta.key, message)
        except Exception as err:  # the run's recording must survive the live view's failure
            log.warning("live view stopped at %s/%s: %r", meta.publisher, meta.key, err)
            live.close()
            self.live = None


def _live_views(settings: RecorderSettings, epoch_ns: int) -> LiveViews | None:
    """The live view if asked for (LiveViewError if its port is taken), its URL logged."""
    if settings.foxglove is None:
        return None
    # imported here: the decoders and the SDK would slow every other recorder's start
    from rlrws.bus.foxglove_live import LiveViews

    live = LiveViews(settings.foxglove, epoch_ns, settings.node.bus.run_id)
    log.info("live in Foxglove: %s (open connection, Foxglove WebSocket)", live.url)
    return live


def _parser() -> argparse.ArgumentParser:
    parser = OneLineParser(prog="rlrws-record", description=__doc__.splitlines()[0])
    parser.add_argument("--config", help="RecorderSettings as .json or .toml")
    parser.add_argument("--run-id", help="the run to record (keys rlrws/<run-id>/**)")
    parser.add_argument("--endpoint", action="append", help="hub endpoint, tcp/127.0.0.1:PORT")
    parser.add_argument("--out", type=Path, help="output .mcap file")
    parser.add_argument("--name", default="recorder", help="node name (lockstep participant)")
    parser.add_argument(
        "--credentials", type=Path, metavar="FILE", help="the recorder's credentials file"
    )
    role = parser.add_mutually_exclusive_group()
    role.add_argument("--lockstep", action="store_true", help="take part in lockstep")
    role.add_argument(
        "--observe",
        action="store_true",
        help="record a lockstep run from outside its barrier (log_time = delivery time)",
    )
    parser.add_argument(
        "--raw-only",
        action="store_true",
        help="write raw channels only (no decoded channels at the end); --decode-from adds them",
    )
    parser.add_argument(
        "--export-can",
        type=Path,
        metavar="FILE.blf|.asc",
        help="no recording: write the CAN frames of --from's recording to FILE through "
        "python-can's writer for its suffix, stamped in Unix time (rlrws.bus.can_export)",
    )
    parser.add_argument(
        "--from", dest="from_recording", type=Path, metavar="IN.mcap", help="with --export-can"
    )
    parser.add_argument(
        "--decode-from",
        type=Path,
        metavar="IN.mcap",
        help="no recording: IN.mcap with its decoded channels and GNSS fixes to --out (may be "
        "IN.mcap itself)",
    )
    parser.add_argument(
        "--with-clock",
        action="store_true",
        help="also record the lockstep protocol's grants and acks (@clock/**)",
    )
    parser.add_argument(
        "--foxglove",
        type=int,
        nargs="?",
        const=DEFAULT_PORT,
        metavar="PORT",
        help="also serve the views live to Foxglove on ws://127.0.0.1:PORT "
        f"(default {DEFAULT_PORT})",
    )
    parser.add_argument("--epoch-unix-s", type=float, default=0.0, help="realtime run epoch")
    parser.add_argument("--utc-epoch", help="UTC of clock time 0 (ISO 8601)")
    return parser


def _settings(args: argparse.Namespace, parser: argparse.ArgumentParser) -> RecorderSettings:
    if args.config:
        return load_settings_file(RecorderSettings, args.config)
    if not (args.run_id and args.out):
        parser.error("give --config FILE, or --run-id and --out")
    bus: dict[str, Any] = {"run_id": args.run_id}
    if args.endpoint:
        bus["endpoints"] = args.endpoint
    if args.credentials:
        bus["credentials_file"] = args.credentials
    node = {
        "name": args.name,
        "bus": BusSettings.model_validate(bus),
        "time_mode": "lockstep" if args.lockstep else "realtime",
        "epoch_unix_s": args.epoch_unix_s,
        "utc_epoch": args.utc_epoch,
    }
    return RecorderSettings(
        node=NodeSettings.model_validate(node),
        out=args.out,
        log_time="delivery" if args.observe else "clock",
        decode=not args.raw_only,
        record_clock=args.with_clock,
        foxglove=None if args.foxglove is None else {"port": args.foxglove},
    )


def main(argv: list[str] | None = None) -> int:
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(name)s %(message)s")
    parser = _parser()
    args = parser.parse_args(argv)
    if args.export_can is not None:
        return _export_can(parser, args.export_can, args.from_recording)
    if args.decode_from is not None:
        if args.out is None:
            parser.error("--decode-from needs --out")
        from rlrws.bus.recording_views import decode_recording

        try:
            count = decode_recording(args.decode_from, args.out)
        except (OSError, McapError) as err:
            print(f"rlrws-record: cannot decode {args.decode_from}: {err}", file=sys.stderr)
            return 2
        log.info("decoded %d messages of %s into %s", count, args.decode_from, args.out)
        return 0
    try:
        settings = _settings(args, parser)
        recorder = Recorder(settings)
    except (SettingsFileError, ValidationError, ConnectionError, OSError, LiveViewError) as err:
        print(f"rlrws-record: {err}", file=sys.stderr)
        return 2
    recorder.run()
    log.info("recorded %d messages to %s", recorder.recorded, settings.out)
    return 0


def _export_can(parser: argparse.ArgumentParser, out: Path, recording: Path | None) -> int:
    if recording is None:
        parser.error("--export-can needs --from RECORDING.mcap")
    from rlrws.bus.can_export import CanExportError, export_can

    try:
        count = export_can(recording, out)
    except CanExportError as err:
        print(f"rlrws-record: {err}", file=sys.stderr)
        return 2
    print(f"{count} CAN frames of {recording} written to {out}")
    return 0


def cli() -> NoReturn:
    """The `rlrws-record` console script: `main`, then a quick exit (see `process_exit`)."""
    exit_after(main)


if __name__ == "__main__":
    cli()
