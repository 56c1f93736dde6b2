"""J2735 units <-> SI, in one place.

Typed objects carry SI (m, m/s, m/s^2, degrees, s) and `None` for "unavailable"; the wire
carries J2735 integers (0.02 m/s, 1e-7 degree, 0.0125 degree, ...) with a reserved raw value
for "unavailable". Each `Quantity` below states one such element once: its LSB, its valid raw
range and its unavailable value, so decoding and encoding cannot disagree.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from rlrws.j2735.errors import EncodeError

STANDARD_GRAVITY_MPS2 = 9.80665
_NUMBER = (int, float)


@dataclass(frozen=True, slots=True)
class Quantity:
    """One J2735 numeric element: si = raw * lsb; `unavailable` raw value maps to None."""

    name: str
    lsb: float
    minimum: int
    maximum: int
    unavailable: int | None = None
    wrap_raw: int | None = None  # angles: raw values are taken modulo this (360 degrees)

    _divisor: int | None = field(init=False, repr=False, compare=False)
    """The raw values per SI unit when that is an integer (else None): dividing by an exact
    integer gives the nearest float to the decimal (1.9, not 1.9000000000000001 as 190 * 0.01
    does). Computed once: `to_si` runs for every number of every decoded message."""

    def __post_init__(self) -> None:
        per_si = 1.0 / self.lsb
        divisor = round(per_si) if abs(per_si - round(per_si)) < 1e-9 else None
        object.__setattr__(self, "_divisor", divisor)

    def to_si(self, raw: int) -> float | None:
        if raw == self.unavailable:
            return None
        divisor = self._divisor
        return raw / divisor if divisor is not None else raw * self.lsb

    def from_si(self, si: float | None, field: str) -> int:
        """Raw value for `si`; EncodeError naming `field` if it is NaN or out of range."""
        if si is None:
            if self.unavailable is None:
                raise EncodeError(field, f"{self.name} has no 'unavailable' value; give a number")
            return self.unavailable
        if not isinstance(si, _NUMBER) or not math.isfinite(si):
            raise EncodeError(field, f"expected a finite number, got {si!r}")
        raw = round(si / self.lsb)
        if self.wrap_raw is not None:
            raw %= self.wrap_raw
        if not self.minimum <= raw <= self.maximum:
            low, high = self.minimum * self.lsb, self.maximum * self.lsb
            raise EncodeError(field, f"{si!r} outside {self.name} range [{low:g}, {high:g}]")
        return raw


LATITUDE = Quantity("Latitude (deg)", 1e-7, -900_000_000, 900_000_000, 900_000_001)
LONGITUDE = Quantity("Longitude (deg)", 1e-7, -1_799_999_999, 1_800_000_000, 1_800_000_001)
ELEVATION = Quantity("Elevation (m)", 0.1, -4095, 61439, -4096)
SPEED = Quantity("Speed (m/s)", 0.02, 0, 8190, 8191)
VELOCITY = Quantity("Velocity (m/s)", 0.02, 0, 8190, 8191)
HEADING = Quantity("Heading (deg)", 0.0125, 0, 28799, 28800, wrap_raw=28800)
ANGLE = Quantity("Angle (deg)", 0.0125, 0, 28799, None, wrap_raw=28800)
STEERING_ANGLE = Quantity("SteeringWheelAngle (deg)", 1.5, -126, 126, 127)
ACCELERATION = Quantity("Acceleration (m/s^2)", 0.01, -2000, 2000, 2001)
VERTICAL_ACCELERATION = Quantity(
    "VerticalAcceleration (m/s^2)", 0.02 * STANDARD_GRAVITY_MPS2, -126, 127, -127
)
YAW_RATE = Quantity("YawRate (deg/s)", 0.01, -32767, 32767)
SEMI_AXIS = Quantity("SemiAxisAccuracy (m)", 0.05, 0, 254, 255)
SEMI_MAJOR_ORIENTATION = Quantity("SemiMajorAxisOrientation (deg)", 360 / 65535, 0, 65534, 65535)
VEHICLE_WIDTH = Quantity("VehicleWidth (m)", 0.01, 0, 1023)
VEHICLE_LENGTH = Quantity("VehicleLength (m)", 0.01, 0, 4095)
LANE_WIDTH = Quantity("LaneWidth (m)", 0.01, 0, 32767)
D_WIDTH = Quantity("dWidth (m)", 0.01, -512, 511)
D_ELEVATION = Quantity("dElevation (m)", 0.1, -512, 511)
SCALE = Quantity("Scale-B12 (fraction)", 0.0005, -2048, 2047)

#: Node offsets: LSB 1 cm; the forms node-XY1..XY6 and their signed bit widths.
NODE_OFFSET_LSB_M = 0.01
NODE_FORM_BITS: dict[str, int] = {
    "node-XY1": 10,
    "node-XY2": 11,
    "node-XY3": 12,
    "node-XY4": 13,
    "node-XY5": 14,
    "node-XY6": 16,
}

#: DrivenLineOffsetSm / Lg (ComputedLane offsets): LSB 1 cm.
DRIVEN_LINE_SMALL_CM = 2047
DRIVEN_LINE_LARGE_CM = 32767


def node_offset_m(raw_cm: int) -> float:
    return raw_cm * NODE_OFFSET_LSB_M


def node_offset_cm(value_m: float, field: str) -> int:
    if not isinstance(value_m, int | float) or not math.isfinite(value_m):
        raise EncodeError(field, f"expected a finite offset in metres, got {value_m!r}")
    return round(value_m / NODE_OFFSET_LSB_M)


def smallest_node_form(dx_cm: int, dy_cm: int) -> str | None:
    """The smallest node-XY form holding both offsets, or None if only node-LatLon will do."""
    for form, bits in NODE_FORM_BITS.items():
        half = 1 << (bits - 1)
        if -half <= dx_cm < half and -half <= dy_cm < half:
            return form
    return None
