"""The recorder: every message under a run's prefix, written to MCAP.

Each (publisher, key) gets a raw channel (topic = the full key, encoding `octet-stream`, the
payload as sent) and a decoded channel (topic = key + `.json`, encoding `json`): the envelope
fields plus the message as JSON (V2X keys: the canonical J2735 JSON of `rlrws.j2735`; CAN keys:
the frame fields; JSON payloads: the JSON itself; anything undecodable: hex and the reason).

Times are the run's clock in nanoseconds: publish_time = the emitter's created_s, log_time =
the delivery time (the recorder's clock when it handles the message: exactly deliver_at_s in
lockstep, the real arrival in realtime). The `rlrws` metadata record gives run_id, time_mode
and utc_epoch, so t_s = time / 1e9 maps back to UTC.

A lockstep run can be recorded two ways. As an ordinary participant (`--lockstep`, name
`recorder` unless told otherwise) the rig lists it among the participants and the barrier
waits for it at every round. As an observer (`--observe`, what the rig does) it stays out of
the barrier, so decoding and writing never slow the run down, and stamps each message's
log_time with its envelope's `deliver_at_s`, which in lockstep is exactly when it was delivered;
it writes in arrival order (MCAP readers order by log_time). Heartbeats (`node/...`) are
recorded on arrival, at the clock's current time (observer: at their `deliver_at_s` too).
The lockstep protocol's own grants and acks (`@clock/...`, 30 % of a lockstep run's messages,
out of reach of the `**` subscription) are recorded the same way with `--with-clock`, for
debugging the protocol.

    rlrws-record --run-id RUN --endpoint tcp/127.0.0.1:7447 --out run.mcap [--lockstep|--observe]
                 [--with-clock]
    rlrws-record --config recorder.json      # RecorderSettings
    rlrws-record --decode-from raw.mcap --out decoded.mcap

`--raw-only` (`decode = false` in a config file, as the rig runs it) skips the live
decoding, which is half the recorder's CPU and on a small machine competes with the run;
`--decode-from` adds the decoded channels later, through the same decoders.
"""

from __future__ import annotations

import argparse
import json
import logging
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any, Literal, NoReturn

from mcap.exceptions import McapError
from mcap.reader import make_reader
from mcap.writer import CompressionType, Writer
from pydantic import BaseModel, ConfigDict, Field, ValidationError

from rlrws.bus import keys
from rlrws.bus.config import BusSettings, SettingsFileError, load_settings_file
from rlrws.bus.envelope import Envelope
from rlrws.bus.node import Node, NodeSettings
from rlrws.bus.process_exit import exit_after

log = logging.getLogger(__name__)
CHUNK_BYTES = 64 * 1024  # a killed recorder loses at most about this much
LINGER_S = 0.1
"""After a stop, the recorder records on until nothing came for this long."""


class RecorderSettings(BaseModel):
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
        description="also write the decoded JSON channel of every message as it comes; off: "
        "raw channels only (half the recorder's CPU), `--decode-from` adds them afterwards",
    )
    record_clock: bool = Field(
        False,
        description="also record the lockstep grants and acks (`@clock/**`): for debugging "
        "the protocol; a third of a lockstep run's messages",
    )


def _j2735_decoder() -> Callable[[bytes], Any] | None:
    """The canonical-JSON decoder of rlrws.j2735, imported lazily (None if unavailable)."""
    try:
        from rlrws.j2735.canonical import to_canonical
        from rlrws.j2735.frame import decode_raw
    except ImportError as err:
        log.warning("rlrws.j2735 unavailable (%s): V2X payloads recorded as hex", err)
        return None
    return lambda data: to_canonical(decode_raw(data))


def _json_default(value: object) -> object:
    return value.hex() if isinstance(value, bytes | bytearray) else str(value)


class McapSink:
    """The MCAP file of a recording: a raw channel per (publisher, key) and, if `decode`, its
    decoded JSON channel. Both the live recorder and `--decode-from` write through it."""

    def __init__(self, out: Path, metadata: dict[str, str], decode: bool) -> None:
        self._file = out.open("wb")
        self._writer = Writer(self._file, chunk_size=CHUNK_BYTES, compression=CompressionType.ZSTD)
        self._writer.start(profile="", library="rlrws-record")
        self._writer.add_metadata("rlrws", metadata)
        self._decode = decode
        self._channels: dict[tuple[str, str], tuple[int, int | None]] = {}
        self._j2735: Callable[[bytes], Any] | None | bool = False  # False: not imported yet
        self.clamped = 0
        self._finished = False

    def _channel_ids(self, topic: str, publisher: str, key: str) -> tuple[int, int | None]:
        ids = self._channels.get((publisher, key))
        if ids is None:
            info = {"publisher": publisher, "key": key}
            raw = self._writer.register_channel(topic, "octet-stream", 0, info)
            decoded = (
                self._writer.register_channel(topic + ".json", "json", 0, info)
                if self._decode
                else None
            )
            ids = self._channels[(publisher, key)] = (raw, decoded)
        return ids

    def _ns(self, t_s: float) -> int:
        if t_s < 0:
            self.clamped += 1
            return 0
        return round(t_s * 1e9)

    def write(self, topic: str, meta: Envelope, delivered_s: float, payload: bytes) -> None:
        """One message: raw, and decoded with the envelope's fields if this sink decodes."""
        raw_id, json_id = self._channel_ids(topic, meta.publisher, meta.key)
        log_ns = self._ns(delivered_s)
        publish_ns = self._ns(meta.created_s)
        sequence = meta.seq & 0xFFFFFFFF
        self._writer.add_message(raw_id, log_ns, payload, publish_ns, sequence)
        if json_id is None:
            return
        decoded = {
            "publisher": meta.publisher,
            "seq": meta.seq,
            "created_s": meta.created_s,
            "deliver_at_s": meta.deliver_at_s,
            **self.decode(meta.key, payload),
        }
        data = json.dumps(decoded, default=_json_default).encode()
        self._writer.add_message(json_id, log_ns, data, publish_ns, sequence)

    def decode(self, key: str, payload: bytes) -> dict[str, Any]:
        """{"decoder": ..., "message": ...} for a payload on `key`; hex plus "error" if not."""
        try:
            if key in keys.V2X_KEYS:
                if self._j2735 is False:
                    self._j2735 = _j2735_decoder()
                if not callable(self._j2735):
                    return {"decoder": "hex", "message": payload.hex()}
                return {"decoder": "j2735", "message": self._j2735(payload)}
            if key.startswith("can/"):
                # python-can is imported only to decode: a raw-only recorder starts without it
                from rlrws.bus.can_zenoh import decode_can_frame

                msg = decode_can_frame(payload)
                return {
                    "decoder": "can",
                    "message": {
                        "arbitration_id": msg.arbitration_id,
                        "is_extended_id": msg.is_extended_id,
                        "is_fd": msg.is_fd,
                        "is_remote_frame": msg.is_remote_frame,
                        "dlc": msg.dlc,
                        "data": bytes(msg.data).hex(),
                        "timestamp": msg.timestamp,
                    },
                }
            return {"decoder": "json", "message": json.loads(payload)}
        except ValueError as err:  # CanFrameError, bad JSON or UTF-8 among them
            return {"decoder": "hex", "message": payload.hex(), "error": str(err)}
        except Exception as err:  # a decoder bug must not stop the recording
            return {"decoder": "hex", "message": payload.hex(), "error": repr(err)}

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
        self.sink = McapSink(
            settings.out,
            {
                "run_id": settings.node.bus.run_id,
                "time_mode": settings.node.time_mode,
                "log_time": settings.log_time,
                "utc_epoch": self.node.clock.utc_epoch.isoformat(),
                "time_unit": "ns of run clock seconds",
            },
            settings.decode,
        )
        self.recorded = 0
        # observing a lockstep run, log_time is the envelope's: nothing to react to on time
        self.node.batch_arrivals = settings.log_time == "delivery"
        self.node.subscribe("**", self._on_message)
        if settings.record_clock:
            self.node.subscribe(keys.CLOCK_ALL, self._on_message)

    def run(self) -> None:
        """Record until SIGTERM/SIGINT or `stop()` and what is in flight has come, then finish
        the file."""
        try:
            self.node.run(linger_s=LINGER_S)
        finally:
            self.finish()

    def stop(self) -> None:
        self.node.stop()

    def finish(self) -> None:
        """Write the MCAP summary and close the file (idempotent)."""
        self.sink.finish()

    def _on_message(self, payload: bytes, meta: Envelope) -> None:
        delivered_s = (
            meta.deliver_at_s if self.settings.log_time == "delivery" else self.node.clock.now_s()
        )
        self.sink.write(keys.full_key(self.node.prefix, meta.key), meta, delivered_s, payload)
        self.recorded += 1
        if self.recorded % 1000 == 0:
            self.node.status("ok", recorded=self.recorded)


def decode_recording(src: Path, out: Path) -> int:
    """Copy the raw recording `src` to `out` with a decoded JSON channel per raw channel (a
    recording made with `decode` off); returns the number of messages. Times are those of
    the file, to the nanosecond. `out` appears only once complete."""
    if out.resolve() == src.resolve():
        raise OSError(f"{out} is the input itself: give another --out")
    part = out.with_name(out.name + ".part")
    try:
        with src.open("rb") as stream:
            reader = make_reader(stream)
            metadata = next(
                (dict(m.metadata) for m in reader.iter_metadata() if m.name == "rlrws"), {}
            )
            sink = McapSink(part, {**metadata, "decoded_from": src.name}, decode=True)
            count = 0
            try:
                for _schema, channel, msg in reader.iter_messages(log_time_order=False):
                    if channel.message_encoding != "octet-stream":
                        continue  # already a decoded channel
                    meta = Envelope(
                        channel.metadata.get("publisher", ""),
                        msg.sequence,
                        msg.publish_time / 1e9,
                        msg.log_time / 1e9,
                        channel.metadata.get("key", ""),
                    )
                    sink.write(channel.topic, meta, meta.deliver_at_s, msg.data)
                    count += 1
            finally:
                sink.finish()
        part.replace(out)
    finally:
        part.unlink(missing_ok=True)
    return count


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="rlrws-record", description=__doc__.splitlines()[0])
    parser.add_argument("--config", help="RecorderSettings as .json or .toml")
    parser.add_argument("--run-id", help="the run to record (keys rlrws/<run-id>/**)")
    parser.add_argument("--endpoint", action="append", help="hub endpoint, tcp/127.0.0.1:PORT")
    parser.add_argument("--out", type=Path, help="output .mcap file")
    parser.add_argument("--name", default="recorder", help="node name (lockstep participant)")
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
        help="write raw channels only (no live decoding); --decode-from adds them later",
    )
    parser.add_argument(
        "--decode-from",
        type=Path,
        metavar="IN.mcap",
        help="no recording: copy IN.mcap to --out with the decoded JSON channels added",
    )
    parser.add_argument(
        "--with-clock",
        action="store_true",
        help="also record the lockstep protocol's grants and acks (@clock/**)",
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
    )


def main(argv: list[str] | None = None) -> int:
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(name)s %(message)s")
    parser = _parser()
    args = parser.parse_args(argv)
    if args.decode_from is not None:
        if args.out is None:
            parser.error("--decode-from needs --out")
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
    except (SettingsFileError, ValidationError, ConnectionError, OSError) as err:
        print(f"rlrws-record: {err}", file=sys.stderr)
        return 2
    recorder.run()
    log.info("recorded %d messages to %s", recorder.recorded, settings.out)
    return 0


def cli() -> NoReturn:
    """The `rlrws-record` console script: `main`, then a quick exit (see `process_exit`)."""
    exit_after(main)


if __name__ == "__main__":
    cli()
