"""The bases of the messages: `BusMessage` for a bus sample, `Message` for a file.

A bus sample is parsed by every subscriber each time it arrives (the truth ten times a
simulated second in two simulators, the warner's warning and prediction in the rig) and built
by its publisher as often, so `BusMessage` is a `msgspec.Struct`: typed decoding straight from
the JSON bytes with its constraints checked (`from_json`, about a tenth of a pydantic model's
cost), and plain attribute access. A file that a user writes or edits (the world geometry) is
validated once at the edge, by `Message`, a pydantic model as the settings are.

Both are frozen and ignore unknown fields, so a publisher may add fields without breaking its
subscribers. A sample's JSON (`to_json_bytes`, msgspec's encoder) is compact, its fields in
their declared order, each number the shortest text that reads back as the same double (as
Python's `repr`, but `1e-05` is written `0.00001` and `1e+16` `1e16`): the values a subscriber
reads are the publisher's to the bit, and any JSON of the same values decodes the same.
"""

from __future__ import annotations

import sys
from functools import cache
from typing import Annotated, Any, Self

import msgspec
from pydantic import ConfigDict

from rlrws.common.settings_file import StrictNumbers

MAX_FLOAT = sys.float_info.max
Finite = Annotated[float, msgspec.Meta(ge=-MAX_FLOAT, le=MAX_FLOAT)]
"""A number that is finite (no NaN, no infinity, which JSON cannot carry): checked where a
message is parsed, also from Python data (`BusMessage.from_dict`)."""
NonNegative = Annotated[float, msgspec.Meta(ge=0, le=MAX_FLOAT)]
"""A finite number >= 0."""


class MessageError(ValueError):
    """A sample that is not valid JSON of its message, naming the message and the field."""


class BusMessage(msgspec.Struct, frozen=True, kw_only=True):
    """A bus sample. Its field constraints (`msgspec.Meta`) are checked where it is parsed
    (`from_json`, `from_dict`); a publisher builds it from its own values with the class's
    constructor, which checks only what `__post_init__` does. JSON carries no NaN and no
    infinity, and every number field is `Finite` or bounded, so a parsed number is finite."""

    @classmethod
    def from_json(cls, payload: bytes | str) -> Self:
        """The message of a sample's JSON; MessageError naming the message and where it is
        wrong."""
        try:
            return _decoder(cls).decode(payload)  # type: ignore[no-any-return]
        except msgspec.DecodeError as exc:
            raise MessageError(f"{cls.__name__}: {exc}") from None

    @classmethod
    def from_dict(cls, data: Any) -> Self:
        """The message of JSON-like data (a dict as `json.loads` gives it); MessageError as
        `from_json`."""
        try:
            return msgspec.convert(data, cls, strict=False)
        except msgspec.ValidationError as exc:
            raise MessageError(f"{cls.__name__}: {exc}") from None

    def to_dict(self) -> dict[str, Any]:
        """The message as JSON-like data: its fields in their order, nested messages as dicts,
        enums as their values, tuples as lists, a float's or an int's subclass (NumPy's
        float64 in a diagnostic) as the float or int."""
        return msgspec.to_builtins(self, str_keys=True, enc_hook=_plain_number)  # type: ignore[no-any-return]

    def to_json_bytes(self) -> bytes:
        """The sample's payload: the message as compact JSON, its fields in their order; a
        number that is not finite is null (JSON has neither), which its subscribers refuse
        where a number belongs."""
        return _ENCODER.encode(self)


def _plain_number(value: Any) -> float | int:
    if isinstance(value, float):
        return float(value)
    if isinstance(value, int):
        return int(value)
    raise TypeError(f"{type(value).__name__} is not a JSON value")


_ENCODER = msgspec.json.Encoder(enc_hook=_plain_number)


@cache
def _decoder(cls: type[BusMessage]) -> msgspec.json.Decoder[Any]:
    return msgspec.json.Decoder(cls)


def prepare_decoders() -> None:
    """Build now the JSON decoder of every bus message class defined so far (1-2 ms of CPU
    each on its first `from_json`): a fork server does it once for all its forks."""
    pending: list[type[BusMessage]] = [BusMessage]
    while pending:
        cls = pending.pop()
        pending.extend(cls.__subclasses__())
        if cls is not BusMessage:
            _decoder(cls)


class Message(StrictNumbers):
    """A file's model (the world geometry): validated once where it is read."""

    model_config = ConfigDict(frozen=True, extra="ignore", allow_inf_nan=False)
