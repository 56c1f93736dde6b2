"""The layout of a run's MCAP recording: topics, encodings and times, in one place for the
recorder (which writes the raw channels live) and `rlrws.bus.recording_views` (which adds the
decoded channels after the run).

Every channel uses MCAP's registered `json` message encoding with a `jsonschema` schema, the
pair Foxglove and Lichtblick both read. A raw channel keeps the payload exactly as sent, as
base64 in `{"data": ...}` with `contentEncoding: base64` (Foxglove's convention for bytes in
JSON); no registered encoding carries opaque bytes as they are.

Topics hold the publisher and the key but not the run id, so one layout file
(`docs/foxglove-layout.json`) fits every run, and two publishers of one key (the simulator's
and the warner's `can/vehicle`) are two topics:

    /<publisher>/<key>        the decoded view (J2735 JSON, CAN frame and signals, JSON)
    /raw/<publisher>/<key>    the payload as sent
    /fix/<vehicle>            foxglove.LocationFix of a BSM: `ego`, or a connected vehicle's
                              TemporaryID in hex

Times are UTC nanoseconds: the run clock's t = 0 is the scenario's `utc_t0`, so
time = utc_t0 + t (to the nanosecond in lockstep, whatever the wall clock said).
"""

from __future__ import annotations

import base64
import json
import math
from dataclasses import dataclass
from datetime import UTC, datetime, timedelta
from typing import Any, Protocol

RAW_SCHEMA_NAME = "rlrws.RawPayload"
RAW_SCHEMA: dict[str, Any] = {
    "title": RAW_SCHEMA_NAME,
    "description": "a bus payload exactly as sent",
    "type": "object",
    "properties": {
        "data": {"type": "string", "contentEncoding": "base64"},
        "created_s": {"type": "number", "description": "the envelope's created_s, exactly"},
        "deliver_at_s": {"type": "number", "description": "the envelope's deliver_at_s, exactly"},
    },
    "required": ["data"],
}
MESSAGE_ENCODING = "json"
"""The message encoding of every channel but Foxglove's own types (protobuf)."""
SCHEMA_ENCODING = "jsonschema"
METADATA_NAME = "rlrws"
_UNIX_EPOCH = datetime(1970, 1, 1, tzinfo=UTC)


@dataclass(frozen=True, slots=True)
class ChannelMessage:
    """One message of a channel as MCAP stores it: what the recorder writes of each sample, and
    what the decoded views are made from, in a recording after the run or live."""

    log_ns: int
    publish_ns: int
    sequence: int
    data: bytes


def schema_bytes(schema: dict[str, Any]) -> bytes:
    """A channel's JSON Schema as its schema record (and a live view's advertisement) holds
    it."""
    return json.dumps(schema).encode()


class _SdkSchema(Protocol):
    """A schema as the Foxglove SDK gives it (`foxglove.Schema`)."""

    name: str
    encoding: str
    data: bytes


@dataclass(frozen=True, slots=True)
class ChannelSchema:
    """A channel's schema as a recording's schema record and a live view's advertisement hold
    it: its name, its encoding (`jsonschema`, or `protobuf` for Foxglove's own types) and its
    bytes."""

    name: str
    encoding: str
    data: bytes

    @classmethod
    def json(cls, schema: dict[str, Any]) -> ChannelSchema:
        """A JSON Schema (named by its `title`)."""
        return cls(schema["title"], SCHEMA_ENCODING, schema_bytes(schema))

    @classmethod
    def of(cls, sdk: _SdkSchema) -> ChannelSchema:
        """A schema of the Foxglove SDK (`foxglove.messages.X.get_schema()`)."""
        return cls(sdk.name, sdk.encoding, bytes(sdk.data))


RAW_CHANNEL_SCHEMA = ChannelSchema.json(RAW_SCHEMA)


def raw_topic(publisher: str, key: str) -> str:
    return f"/raw/{publisher}/{key}"


def decoded_topic(publisher: str, key: str) -> str:
    return f"/{publisher}/{key}"


def fix_topic(vehicle: str) -> str:
    return f"/fix/{vehicle}"


def raw_message(payload: bytes, created_s: float, deliver_at_s: float) -> bytes:
    """The JSON message of a raw channel (`RAW_SCHEMA`): the payload, and the envelope's two
    times as the floats they were (log and publish times are rounded to the nanosecond; a
    replay gives a warner the very same input ages from these, `hil.recordings.warner_replay`).

    Written per message of a run, so a finite float time is formatted as `json.dumps` writes
    it (its repr) without building and encoding a dict; JSON writes anything else."""
    data = base64.b64encode(payload)
    if _plain(created_s) and _plain(deliver_at_s):
        return b"".join(
            (
                b'{"data":"',
                data,
                b'","created_s":',
                repr(created_s).encode(),
                b',"deliver_at_s":',
                repr(deliver_at_s).encode(),
                b"}",
            )
        )
    times = json.dumps(
        {"created_s": created_s, "deliver_at_s": deliver_at_s}, separators=(",", ":")
    )
    return b'{"data":"' + data + b'",' + times[1:].encode()


def _plain(value: float) -> bool:
    """A float that JSON writes as its repr."""
    return type(value) is float and math.isfinite(value)


def raw_times(message: bytes) -> tuple[float, float] | None:
    """(created_s, deliver_at_s) of a raw channel's message; None for a recording made before
    raw messages carried them."""
    body = json.loads(message)
    created, deliver = body.get("created_s"), body.get("deliver_at_s")
    if isinstance(created, int | float) and isinstance(deliver, int | float):
        return float(created), float(deliver)
    return None


def raw_payload(message: bytes) -> bytes:
    """The payload back from a raw channel's message (ValueError if it is not one)."""
    body = json.loads(message)
    if not isinstance(body, dict) or not isinstance(body.get("data"), str):
        raise ValueError("not a raw payload message")
    return base64.b64decode(body["data"], validate=True)


LATEST_NS = 2**63 - 1
"""The latest time a recording holds: the largest signed 64-bit count of nanoseconds, the
range of the NumPy and pandas `datetime64[ns]` that read a recording's and a campaign's
times (2262-04-11T23:47:16.854775807Z); MCAP's own `log_time` is unsigned, so nothing before
the Unix epoch either."""
LATEST_UNIX_S = LATEST_NS // 1_000_000_000
"""`LATEST_NS` in whole Unix seconds, the bound of an imported time stamp."""


def check_recordable(first: datetime, span_s: float = 0.0) -> None:
    """ValueError unless `first` (UTC) and `span_s` seconds after it fit a recording's time
    range, the Unix epoch to `LATEST_NS`, saying the range (compared without adding to
    `first`, which may be near the end of the datetime's own range)."""
    latest = _UNIX_EPOCH + timedelta(seconds=LATEST_UNIX_S)
    if first < _UNIX_EPOCH or first > latest - timedelta(seconds=span_s):
        raise ValueError(
            f"{first.isoformat()} and {span_s:g} s after it are not within the times a "
            f"recording holds, {_UNIX_EPOCH.isoformat()} to {latest.isoformat()} (2^63 ns)"
        )


def epoch_ns(utc_epoch: datetime) -> int:
    """UTC nanoseconds of the run clock's t = 0 (exact: datetimes are whole microseconds)."""
    return (utc_epoch - _UNIX_EPOCH) // timedelta(microseconds=1) * 1000
