"""prepare_decoders: a fork server builds the bus messages' JSON decoders once."""

from __future__ import annotations

from rlrws.messages.base import BusMessage, _decoder, prepare_decoders
from rlrws.messages.truth import SignalTruth, VehiclesTruth


class _Nested(BusMessage, frozen=True, kw_only=True):
    value: int


class _Deeper(_Nested, frozen=True, kw_only=True):
    extra: int = 0


def test_every_bus_message_class_gets_its_decoder_beforehand() -> None:
    _decoder.cache_clear()
    prepare_decoders()
    misses = _decoder.cache_info().misses
    for cls in (VehiclesTruth, SignalTruth, _Nested, _Deeper):
        _decoder(cls)
    assert _decoder.cache_info().misses == misses
    assert _Deeper.from_json(b'{"value": 3, "extra": 4}') == _Deeper(value=3, extra=4)
