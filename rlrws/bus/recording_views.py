"""The decoded views of a recording, added after it was made: what Foxglove and Lichtblick show.

From the raw channels of a recording (`rlrws.bus.mcap_format`), `decode_recording` writes a
new file with, besides those raw channels:

- per raw channel, its decoded channel `/<publisher>/<key>`: the envelope (publisher, seq,
  created_s, deliver_at_s on the run clock) and `decoder` plus the message as JSON: the
  canonical J2735 JSON of `rlrws.j2735` for the V2X keys, the frame fields and the DBC's signals
  for `can/*`, the JSON object itself otherwise (checked with the key's model where it has one:
  `rlrws.bus.view_schemas.model_of`); when a payload does not decode, `hex` and `error`
  instead of `message`. Its `jsonschema` schema is the key's (`rlrws.bus.view_schemas`: from
  the message model, the ASN.1 types or the DBC), known before the first message, and every
  message is valid against it;
- per vehicle with a BSM, `foxglove.LocationFix` messages for the map panel: `/fix/ego` from
  the ego's GNSS BSMs (`obu/gnss`), `/fix/<TemporaryID>` from the connected vehicles' BSMs the
  OBU hands on (`obu/v2x`). Their schema and encoding are the Foxglove SDK's (protobuf:
  `foxglove.messages.LocationFix`), so the map panel gets the very type Foxglove defines.

Decoding runs once the recording is complete: while the run goes on, the recorder only writes
the payloads, which keeps the run's CPU for the run. `ViewDecoder` makes the views of one
message at a time, in recording order, for this and for the live view of a run in Foxglove
(`rlrws.bus.foxglove_live`), which therefore sends the very messages the file gets, on
channels with the very schemas. A recording whose recorder was killed (no summary, a torn last
chunk) is read as far as it goes, so the rewritten file is complete and indexed.

A run's recording keeps its raw frames only unless its user asks for the views (`rlrws-hil run
--decode`): decoding costs more CPU than many a run, and most recordings are never opened.
Whoever needs the views makes them on first use (`ensure_decoded`, `rlrws-record
--decode-from`); `is_decoded` tells a recording that has them (metadata `decoded = "true"`).
"""

from __future__ import annotations

import fcntl
import json
import logging
import math
import struct
from collections.abc import Iterator
from dataclasses import dataclass
from functools import cache
from pathlib import Path
from typing import IO, Any

import cantools.database
import foxglove.messages
from mcap.exceptions import McapError
from mcap.reader import make_reader
from mcap.records import Channel, McapRecord, Message, Metadata, Schema
from mcap.stream_reader import StreamReader
from mcap.writer import CompressionType, Writer

from rlrws.bus import keys, mcap_format, view_schemas
from rlrws.bus.can_zenoh import decode_can_frame
from rlrws.bus.dbc import vehicle_dbc
from rlrws.bus.mcap_format import ChannelMessage, ChannelSchema
from rlrws.j2735.canonical import to_canonical
from rlrws.j2735.frame import decode_raw
from rlrws.j2735.messages import Bsm, BsmCore
from rlrws.j2735.typed_codec import message_from_raw

log = logging.getLogger(__name__)
CHUNK_BYTES = 1024 * 1024
FIX_SOURCES = {keys.OBU_GNSS: "ego", keys.OBU_V2X: None}
"""Keys whose BSMs become LocationFix messages: the ego's GNSS (frame `ego`), the connected
vehicles' (None: frame = their TemporaryID). `v2x/air` is left out: what the OBU relays of it
is on `obu/v2x` already."""
_FIX = foxglove.messages.LocationFix
_Covariance = foxglove.messages.LocationFixPositionCovarianceType
FIX_SCHEMA = ChannelSchema.of(_FIX.get_schema())
"""The schema of `/fix/<vehicle>`: Foxglove's own `foxglove.LocationFix`, as the Foxglove SDK
carries it (protobuf, the encoding of every schema the SDK ships), so the map panel reads the
type it defines and nothing here copies it."""
FIX_ENCODING = "protobuf"


@dataclass(frozen=True, slots=True)
class ViewChannel:
    """A channel of the views: its topic, metadata, schema (known before its first message)
    and message encoding."""

    topic: str
    metadata: dict[str, str]
    schema: ChannelSchema
    message_encoding: str = mcap_format.MESSAGE_ENCODING


@cache
def decoded_channel_schema(key: str) -> ChannelSchema:
    """The schema of `key`'s decoded channel (`rlrws.bus.view_schemas`)."""
    return ChannelSchema.json(view_schemas.decoded_schema(key))


def _json_default(value: object) -> object:
    return value.hex() if isinstance(value, bytes | bytearray) else str(value)


def _finite(value: Any) -> Any:
    """NaN and infinities as null: JSON has no spelling for them that Foxglove parses."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: _finite(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_finite(v) for v in value]
    return value


def _dumps(body: dict[str, Any]) -> bytes:
    try:
        return json.dumps(body, default=_json_default, allow_nan=False).encode()
    except ValueError:
        return json.dumps(_finite(body), default=_json_default, allow_nan=False).encode()


def can_message(payload: bytes) -> dict[str, Any]:
    """The decoded view of a CAN sample: the frame's fields and, for a frame of the DBC, its
    name and signals (`view_schemas.can_frame_schema` declares them)."""
    msg = decode_can_frame(payload)
    frame: dict[str, Any] = {
        "arbitration_id": msg.arbitration_id,
        "is_extended_id": msg.is_extended_id,
        "is_fd": msg.is_fd,
        "is_remote_frame": msg.is_remote_frame,
        "dlc": msg.dlc,
        "data": bytes(msg.data).hex(),
        "timestamp": msg.timestamp,
    }
    try:
        dbc_message = vehicle_dbc().get_message_by_frame_id(msg.arbitration_id)
    except KeyError:
        return frame  # not a frame of the DBC: the bytes only
    try:
        frame["name"] = dbc_message.name
        frame["signals"] = dict(dbc_message.decode(bytes(msg.data), decode_choices=False))
    except cantools.database.DecodeError as err:
        frame["signals_error"] = str(err)
    return frame


def decode_payload(key: str, payload: bytes) -> tuple[dict[str, Any], BsmCore | None]:
    """{"decoder", "message"} of a payload on `key` (or {"decoder": "hex", "hex", "error"}),
    and the BSM's core data if it is a BSM. A JSON payload on a key with a model
    (`view_schemas.model_of`) is decoded only if its model accepts it, so every `message` is
    valid against the channel's schema; the message is the payload's JSON as sent."""
    try:
        if key in keys.V2X_KEYS:
            raw = decode_raw(payload)
            body = {"decoder": "j2735", "message": to_canonical(raw)}
            if raw.type_name == "BasicSafetyMessage":
                typed = message_from_raw(raw.type_name, raw.value)
                return body, typed.core if isinstance(typed, Bsm) else None
            return body, None
        if key.startswith("can/"):
            return {"decoder": "can", "message": can_message(payload)}, None
        model = view_schemas.model_of(key)
        if model is not None:
            model.from_json(payload)  # MessageError (a ValueError) naming the bad field
        message = json.loads(payload)
        if not isinstance(message, dict):
            raise ValueError(f"JSON {type(message).__name__}, not an object")
        return {"decoder": "json", "message": message}, None
    except ValueError as err:  # DecodeError, CanFrameError, bad JSON or UTF-8 among them
        return {"decoder": "hex", "hex": payload.hex(), "error": str(err)}, None
    except Exception as err:  # a decoder bug must not lose the recording
        return {"decoder": "hex", "hex": payload.hex(), "error": repr(err)}, None


def location_fix(
    core: BsmCore, stamp_ns: int, frame_id: str
) -> foxglove.messages.LocationFix | None:
    """The foxglove.LocationFix of a BSM's position (None without one). The covariance is
    approximated from the positional accuracy's semi-major axis, east and north alike."""
    if core.lat_deg is None or core.lon_deg is None:
        return None
    covariance = [0.0] * 9
    kind = _Covariance.Unknown
    if core.semi_major_m is not None:
        covariance[0] = covariance[4] = core.semi_major_m**2
        kind = _Covariance.Approximated
    sec, nsec = divmod(stamp_ns, 1_000_000_000)
    return _FIX(
        timestamp=foxglove.messages.Timestamp(sec=sec, nsec=nsec),
        frame_id=frame_id,
        latitude=core.lat_deg,
        longitude=core.lon_deg,
        altitude=core.elev_m if core.elev_m is not None else 0.0,
        position_covariance=covariance,
        position_covariance_type=kind,
    )


def _records(stream: IO[bytes]) -> Iterator[McapRecord]:
    """The records of a recording in file order, chunks opened, as far as it can be read: a
    torn end (a killed recorder) ends it quietly, a file that is no MCAP raises."""
    started = False
    try:
        for record in StreamReader(stream, validate_crcs=True).records:
            started = True
            yield record
    except (McapError, ValueError, struct.error) as err:  # EndOfFile, a bad CRC, a cut record
        if not started:
            raise
        log.warning("recording ends early (%s): decoding what precedes it", err)


class ViewDecoder:
    """The views of raw messages, one at a time, in the order they were recorded: the one code
    path of a recording's decoded channels (`decode_recording`) and of the live view
    (`rlrws.bus.foxglove_live`). `epoch_ns` is the run clock's t = 0 (the recording's
    `utc_epoch_ns`)."""

    def __init__(self, epoch_ns: int) -> None:
        self.epoch_ns = epoch_ns
        self.raw: dict[tuple[str, str], ViewChannel] = {}
        self.decoded: dict[tuple[str, str], ViewChannel] = {}
        self.fixes: dict[str, ViewChannel] = {}

    @property
    def channels(self) -> list[ViewChannel]:
        """Every channel so far: the raw ones, the decoded ones, the fixes."""
        return [*self.raw.values(), *self.decoded.values(), *self.fixes.values()]

    def add(
        self, publisher: str, key: str, msg: ChannelMessage
    ) -> list[tuple[ViewChannel, ChannelMessage]]:
        """The messages of the views made from one raw message (`msg`, as the recorder wrote
        it), each with its channel: the raw one first, then the decoded one and, from a BSM
        with a position, its fix."""
        meta = {"publisher": publisher, "key": key}
        raw = self.raw.get((publisher, key))
        if raw is None:
            raw = self.raw[(publisher, key)] = ViewChannel(
                mcap_format.raw_topic(publisher, key), meta, mcap_format.RAW_CHANNEL_SCHEMA
            )
        decoded = self.decoded.get((publisher, key))
        if decoded is None:
            decoded = self.decoded[(publisher, key)] = ViewChannel(
                mcap_format.decoded_topic(publisher, key), meta, decoded_channel_schema(key)
            )
        body, bsm = decode_payload(key, mcap_format.raw_payload(msg.data))
        envelope = {
            "publisher": publisher,
            "seq": msg.sequence,
            "created_s": (msg.publish_ns - self.epoch_ns) / 1e9,
            "deliver_at_s": (msg.log_ns - self.epoch_ns) / 1e9,
            **body,
        }
        data = _dumps(envelope)
        views = [
            (raw, msg),
            (decoded, ChannelMessage(msg.log_ns, msg.publish_ns, msg.sequence, data)),
        ]
        if bsm is not None and key in FIX_SOURCES:
            fix = self._fix(bsm, FIX_SOURCES[key], key, msg)
            if fix is not None:
                views.append(fix)
        return views

    def _fix(
        self, core: BsmCore, frame: str | None, key: str, msg: ChannelMessage
    ) -> tuple[ViewChannel, ChannelMessage] | None:
        frame_id = frame or core.temp_id.hex()
        fix = location_fix(core, msg.publish_ns, frame_id)
        if fix is None:
            return None
        channel = self.fixes.get(frame_id)
        if channel is None:
            channel = self.fixes[frame_id] = ViewChannel(
                mcap_format.fix_topic(frame_id),
                {"vehicle": frame_id, "key": key},
                FIX_SCHEMA,
                FIX_ENCODING,
            )
        data = fix.encode()
        return channel, ChannelMessage(msg.log_ns, msg.publish_ns, msg.sequence, data)


class _Views:
    """The channels of the output file, filled from the raw messages of the input."""

    def __init__(self) -> None:
        self.metadata: dict[str, str] = {}
        self._schemas: dict[int, str] = {}
        self._channels: dict[int, Channel] = {}
        self.count = 0
        self._decoder: ViewDecoder | None = None
        self._messages: dict[str, list[ChannelMessage]] = {}

    def read(self, record: McapRecord) -> None:
        """One record of the input, in file order."""
        if isinstance(record, Metadata) and record.name == mcap_format.METADATA_NAME:
            self.metadata = dict(record.metadata)
        elif isinstance(record, Schema):
            self._schemas[record.id] = record.name
        elif isinstance(record, Channel):
            self._channels[record.id] = record
        elif isinstance(record, Message):
            channel = self._channels[record.channel_id]
            if self._schemas.get(channel.schema_id) != mcap_format.RAW_SCHEMA_NAME:
                return  # a decoded channel or a fix: made anew
            msg = ChannelMessage(record.log_time, record.publish_time, record.sequence, record.data)
            for view, message in self.decoder.add(
                channel.metadata["publisher"], channel.metadata["key"], msg
            ):
                self._messages.setdefault(view.topic, []).append(message)
            self.count += 1

    @property
    def decoder(self) -> ViewDecoder:
        """The decoder, made at the first message: the metadata record comes before any."""
        if self._decoder is None:
            self._decoder = ViewDecoder(int(self.metadata.get("utc_epoch_ns", "0")))
        return self._decoder

    def write(self, out: Path, metadata: dict[str, str]) -> None:
        with out.open("wb") as stream:
            writer = Writer(stream, chunk_size=CHUNK_BYTES, compression=CompressionType.ZSTD)
            writer.start(profile="", library="rlrws-record")
            writer.add_metadata(mcap_format.METADATA_NAME, metadata)
            schema_ids: dict[ChannelSchema, int] = {}
            timeline: list[tuple[int, ChannelMessage]] = []
            channels = self.decoder.channels
            topics = [c.topic for c in channels]
            if len(set(topics)) != len(topics):
                raise ValueError(f"two channels of one topic among {sorted(topics)}")
            for channel in channels:
                schema = channel.schema
                if schema not in schema_ids:
                    schema_ids[schema] = writer.register_schema(
                        schema.name, schema.encoding, schema.data
                    )
                channel_id = writer.register_channel(
                    channel.topic, channel.message_encoding, schema_ids[schema], channel.metadata
                )
                timeline.extend((channel_id, m) for m in self._messages[channel.topic])
            timeline.sort(key=lambda item: item[1].log_ns)  # stable: file order among equals
            for channel_id, m in timeline:
                writer.add_message(channel_id, m.log_ns, m.data, m.publish_ns, m.sequence)
            writer.finish()


def decode_recording(src: Path, out: Path) -> int:
    """Write `src`'s raw channels to `out` with their decoded channels and the GNSS fixes
    (any decoded channels `src` has are made anew); returns the number of raw messages.
    `out` may be `src`: it is replaced only once the new file is complete."""
    part = out.with_name(out.name + ".part")
    try:
        views = _Views()
        with src.open("rb") as stream:
            for record in _records(stream):
                views.read(record)
        views.write(part, {**views.metadata, "decoded": "true"})
        part.replace(out)
    finally:
        part.unlink(missing_ok=True)
    return views.count


def add_decoded_channels(recording: Path) -> bool:
    """`decode_recording` in place, for the end of a run: never raises. On any failure the
    recording stays as it was (raw, readable) and the reason is logged; False then."""
    try:
        count = decode_recording(recording, recording)
    except Exception as err:  # the run's raw recording must survive a decoder's failure
        log.warning("no decoded channels added to %s: %r", recording, err)
        return False
    log.info("decoded %d messages of %s", count, recording)
    return True


def _metadata(stream: IO[bytes]) -> dict[str, str] | None:
    """The `rlrws` metadata record of a recording (None without one), read from its head: the
    recorder and `decode_recording` write it before any message."""
    for record in _records(stream):
        if isinstance(record, Metadata) and record.name == mcap_format.METADATA_NAME:
            return dict(record.metadata)
        if isinstance(record, Message | Channel):
            return None
    return None


def is_whole(recording: Path) -> bool:
    """Whether the recording ends with its footer (False for a recorder killed mid-write, whose
    file `decode_recording` makes whole again, and for a file that is no MCAP)."""
    try:
        with recording.open("rb") as stream:
            make_reader(stream).get_summary()
    except (OSError, McapError, ValueError, struct.error):
        return False
    return True


def is_decoded(recording: Path) -> bool:
    """Whether the recording is whole and already has its decoded channels and fixes."""
    try:
        with recording.open("rb") as stream:
            metadata = _metadata(stream)
    except (OSError, McapError, ValueError, struct.error):
        return False
    return metadata is not None and metadata.get("decoded") == "true" and is_whole(recording)


def ensure_decoded(recording: Path) -> bool:
    """The decoded channels on first use: `add_decoded_channels` unless the recording has them
    already; whether it has them now (never raises, as `add_decoded_channels`). Two users at
    once decode it once: the second waits on the first's lock, then finds the views."""
    try:
        with recording.open("rb") as held:
            fcntl.flock(held, fcntl.LOCK_EX)  # on the file as it was: replaced once decoded
            return is_decoded(recording) or add_decoded_channels(recording)
    except OSError as err:
        log.warning("no decoded channels added to %s: %r", recording, err)
        return False
