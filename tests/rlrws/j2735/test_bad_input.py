"""Bad input gives a clear DecodeError / EncodeError, never another exception."""

from __future__ import annotations

import dataclasses
import math
from datetime import UTC, datetime

import pytest

from rlrws.j2735.codec import decode_frame, encode_frame
from rlrws.j2735.errors import DecodeError, EncodeError, UnsupportedMessage
from rlrws.j2735.examples import rig_bsm, rig_spat
from rlrws.j2735.frame import split_frame
from rlrws.j2735.messages import MovementEvent, MovementPhaseState, MovementState, Spat
from rlrws.j2735.schema import MAX_FRAME_BYTES, SCHEMA_PATH, spec

SPAT = rig_spat(datetime(2026, 12, 14, 21, 30, tzinfo=UTC))
SPAT_BYTES = encode_frame(SPAT)


def test_empty_payload() -> None:
    with pytest.raises(DecodeError, match="MessageFrame: empty payload"):
        decode_frame(b"")


def test_oversize_payload() -> None:
    with pytest.raises(DecodeError, match=f"exceeds {MAX_FRAME_BYTES} bytes"):
        decode_frame(SPAT_BYTES + bytes(MAX_FRAME_BYTES))


def test_not_bytes() -> None:
    with pytest.raises(DecodeError, match="expected bytes"):
        decode_frame("0013")  # type: ignore[arg-type]


def test_every_truncation_is_a_decode_error() -> None:
    for n in range(1, len(SPAT_BYTES)):
        with pytest.raises(DecodeError) as info:
            decode_frame(SPAT_BYTES[:n])
        assert info.value.message_type in ("MessageFrame", "SPAT")


def test_trailing_bytes_after_the_frame_are_ignored() -> None:
    assert decode_frame(SPAT_BYTES + b"\xde\xad\xbe\xef" * 8) == SPAT


def test_unsupported_message_id_is_reported_with_the_id() -> None:
    frame = spec().encode("MessageFrame", {"messageId": 31, "value": b"\x00\x01"})
    with pytest.raises(UnsupportedMessage) as info:
        decode_frame(bytes(frame))
    assert info.value.message_id == 31 and info.value.name == "TravelerInformation"
    assert "messageId 31 (TravelerInformation)" in str(info.value)


def test_a_spat_body_under_a_bsm_id_is_a_decode_error() -> None:
    _, inner = split_frame(SPAT_BYTES)
    frame = bytes(spec().encode("MessageFrame", {"messageId": 20, "value": inner}))
    with pytest.raises(DecodeError) as info:
        decode_frame(frame)
    assert info.value.message_type == "BasicSafetyMessage"


def test_out_of_range_time_mark_names_the_field() -> None:
    _, inner = split_frame(SPAT_BYTES)
    value = spec().decode("SPAT", inner)
    value["intersections"][0]["states"][1]["state-time-speed"][0]["timing"]["minEndTime"] = 65535
    frame = spec().encode("MessageFrame", {"messageId": 19, "value": spec().encode("SPAT", value)})
    with pytest.raises(
        DecodeError, match=r"states\[1\].*minEndTime: 65535 outside 0..36111"
    ) as info:
        decode_frame(bytes(frame))
    field = "SPAT.intersections[0].states[1].state-time-speed[0].timing.minEndTime"
    assert info.value.field == field


def test_out_of_range_size_is_a_decode_error() -> None:
    # DescriptiveName is SIZE(1..63), sent in 6 bits, which can also say 64.
    _, inner = split_frame(SPAT_BYTES)
    value = spec().decode("SPAT", inner)
    value["name"] = "x" * 64  # asn1tools without its checks writes the 6-bit length 64
    frame = spec().encode("MessageFrame", {"messageId": 19, "value": spec().encode("SPAT", value)})
    with pytest.raises(DecodeError, match="SPAT: .*name: size 64 outside 1..63"):
        decode_frame(bytes(frame))


def test_encode_error_names_the_bsm_field() -> None:
    bsm = rig_bsm()
    bad = dataclasses.replace(bsm, core=dataclasses.replace(bsm.core, speed_mps=-1.0))
    with pytest.raises(EncodeError) as info:
        encode_frame(bad)
    assert info.value.field == "Bsm.core.speed_mps"
    nan = dataclasses.replace(bsm, core=dataclasses.replace(bsm.core, lat_deg=math.nan))
    with pytest.raises(EncodeError, match=r"Bsm.core.lat_deg: expected a finite number"):
        encode_frame(nan)


def test_encode_error_names_the_spat_field() -> None:
    state = MovementState(300, [MovementEvent(MovementPhaseState.DARK)])
    bad = dataclasses.replace(SPAT.intersections[0], states=[state])
    with pytest.raises(EncodeError, match=r"signalGroup.*300"):
        encode_frame(Spat([bad]))
    timing_without_min = MovementEvent(MovementPhaseState.DARK, max_end=10)
    states = [MovementState(1, [timing_without_min])]
    bad = dataclasses.replace(SPAT.intersections[0], states=states)
    with pytest.raises(EncodeError) as info:
        encode_frame(Spat([bad]))
    assert info.value.field == "Spat.intersections[0].states[0].events[0].min_end"


def test_encoding_something_else_is_an_encode_error() -> None:
    with pytest.raises(EncodeError, match="expected Spat, MapData or Bsm"):
        encode_frame("SPAT")  # type: ignore[arg-type]


def test_schema_file_ships_with_the_package() -> None:
    assert SCHEMA_PATH.is_file() and SCHEMA_PATH.suffix == ".asn"


@pytest.mark.parametrize(
    ("change", "field"),
    [
        ({"temp_id": b"12"}, "BasicSafetyMessage.coreData.id"),
        ({"msg_count": 200}, "BasicSafetyMessage.coreData.msgCnt"),
        ({"transmission": "bogus"}, "Bsm.core.transmission"),
        ({"heading_deg": math.inf}, "Bsm.core.heading_deg"),
    ],
)
def test_encode_error_field_for_schema_constraints(change: dict[str, object], field: str) -> None:
    bsm = rig_bsm()
    with pytest.raises(EncodeError) as info:
        encode_frame(dataclasses.replace(bsm, core=dataclasses.replace(bsm.core, **change)))
    assert info.value.field == field
