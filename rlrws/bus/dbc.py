"""The vehicle network's signals, defined once in `vehicle.dbc` and read with cantools.

The DBC file is the contract with the vehicle (and with any CAN tool pointed at the bus);
this module only loads it and turns its three frames into their typed values
(`rlrws.messages.can_frames`) and back, so no process spells a frame id, scale or bit
position itself.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from functools import cache, lru_cache
from importlib import resources

import can
import cantools
from cantools.database.can import Database, Message
from cantools.database.namedsignalvalue import NamedSignalValue

from rlrws.common.types import WarningStatus
from rlrws.messages.can_frames import ClusterWarning, RadarLead, VehicleDynamics, VehicleFrame

DBC_RESOURCE = "vehicle.dbc"


class DbcError(ValueError):
    """A frame that claims a DBC id but whose bytes or values do not fit the DBC."""


_NAMES: dict[type, str] = {
    VehicleDynamics: "VEHICLE_DYNAMICS",
    RadarLead: "RADAR_LEAD",
    ClusterWarning: "RLRWS_WARNING",
}


@cache
def vehicle_dbc() -> Database:
    """The parsed DBC (loaded once from the package data)."""
    text = resources.files("rlrws.bus").joinpath(DBC_RESOURCE).read_text(encoding="utf-8")
    return cantools.database.load_string(text, database_format="dbc")


def frame_id(kind: type[VehicleFrame]) -> int:
    """Arbitration id of a frame type, as the DBC defines it."""
    return vehicle_dbc().get_message_by_name(_NAMES[kind]).frame_id


def _signals(value: VehicleFrame) -> dict[str, float | int | str]:
    match value:
        case VehicleDynamics():
            return {
                "WheelSpeed": value.speed_mps,
                "LongAccel": value.accel_mps2,
                "BrakePedal": int(value.brake_pressed),
            }
        case RadarLead():
            return {
                "LeadRange": value.range_m,
                "LeadRangeRate": value.range_rate_mps,
                "LeadValid": int(value.valid),
            }
        case ClusterWarning():
            return {
                "WarningValue": value.value,
                "AdvisedAccel": value.advised_accel_mps2,
                "Diameter": value.diameter,
                "Color": value.color,
                "Status": str(value.status),
                "Algorithm": value.algorithm,
            }
    raise TypeError(f"not a DBC frame value: {type(value).__name__}")


def encode(value: VehicleFrame, timestamp_s: float = 0.0) -> can.Message:
    """Encode a typed value as its DBC frame; out-of-range or non-finite values raise DbcError."""
    frame_id, data = _encode(value)
    return can.Message(
        timestamp=timestamp_s, arbitration_id=frame_id, is_extended_id=False, data=data
    )


# The bytes of a frame depend on its (frozen, hashable) value only, the value of a frame on its
# id and bytes only, and a vehicle repeats most frames unchanged (in single-red 85 % of the
# CAN frames equal the one before with the same id): the last few of each are kept rather
# than run through cantools again. Errors are not cached: a bad value raises every time.
_CACHED_FRAMES = 64


@lru_cache(maxsize=_CACHED_FRAMES)
def _encode(value: VehicleFrame) -> tuple[int, bytes]:
    signals = _signals(value)
    for name, sig in signals.items():
        if isinstance(sig, float) and not math.isfinite(sig):
            raise DbcError(f"{_NAMES[type(value)]}.{name} is not finite: {sig}")
    message = vehicle_dbc().get_message_by_name(_NAMES[type(value)])
    try:
        return message.frame_id, bytes(message.encode(signals, strict=True))
    except (cantools.database.EncodeError, KeyError, ValueError) as exc:
        raise DbcError(f"{message.name}: {exc}") from exc


def decode(msg: can.Message) -> VehicleFrame | None:
    """Decode a frame of the DBC; None for an id the DBC does not define.

    A known id with bytes that do not fit (too short, undefined enum value), a physical
    signal saying "not available" or a value outside the DBC's range raises DbcError: such a
    frame carries nothing the warner may use.
    """
    return _decode(msg.arbitration_id, msg.is_extended_id, bytes(msg.data))


def _check_values(message: Message, values: Mapping[str, object]) -> None:
    """Physical signals (those with a unit) must be numbers within their [min|max]."""
    for sig in message.signals:
        if not sig.unit:
            continue
        value = values[sig.name]
        if isinstance(value, NamedSignalValue):
            raise DbcError(f"{message.name}.{sig.name}: {value.name}")
        assert isinstance(value, int | float)
        low, high = sig.minimum, sig.maximum
        if (low is not None and value < low) or (high is not None and value > high):
            raise DbcError(f"{message.name}.{sig.name} {value:g} outside [{low:g}|{high:g}]")


@lru_cache(maxsize=_CACHED_FRAMES)
def _decode(arbitration_id: int, is_extended_id: bool, data: bytes) -> VehicleFrame | None:
    db = vehicle_dbc()
    try:
        message = db.get_message_by_frame_id(arbitration_id)
    except KeyError:
        return None
    if is_extended_id != message.is_extended_frame:
        return None
    try:
        s = message.decode(data, decode_choices=True, scaling=True)
    except (cantools.database.DecodeError, ValueError, KeyError) as exc:
        raise DbcError(f"{message.name}: {exc}") from exc
    _check_values(message, s)
    try:
        match message.name:
            case "VEHICLE_DYNAMICS":
                return VehicleDynamics(
                    speed_mps=float(s["WheelSpeed"]),
                    accel_mps2=float(s["LongAccel"]),
                    brake_pressed=bool(s["BrakePedal"]),
                )
            case "RADAR_LEAD":
                return RadarLead(
                    range_m=float(s["LeadRange"]),
                    range_rate_mps=float(s["LeadRangeRate"]),
                    valid=bool(s["LeadValid"]),
                )
            case _:
                return ClusterWarning(
                    value=float(s["WarningValue"]),
                    advised_accel_mps2=float(s["AdvisedAccel"]),
                    diameter=float(s["Diameter"]),
                    color=str(s["Color"]),
                    status=WarningStatus(str(s["Status"])),
                    algorithm=str(s["Algorithm"]),
                )
    except (TypeError, ValueError) as exc:
        raise DbcError(f"{message.name}: undefined value in {dict(s)}") from exc
