"""What the vehicle network's frames mean: the typed values of `vehicle.dbc`'s three frames.

The bytes, ids and scaling are the DBC's (`rlrws.bus.dbc` encodes and decodes them); these
are the values the OBU puts on the bus and the warner reads, and the warning the warner sends
to the cluster. Frozen and hashable: the codec caches frames by value.
"""

from __future__ import annotations

from dataclasses import dataclass

from rlrws.common.types import WarningStatus


@dataclass(frozen=True, slots=True)
class VehicleDynamics:
    """Ego longitudinal dynamics (VEHICLE_DYNAMICS, 50 Hz)."""

    speed_mps: float
    accel_mps2: float
    brake_pressed: bool


@dataclass(frozen=True, slots=True)
class RadarLead:
    """Forward radar's lead target (RADAR_LEAD, 20 Hz); range and rate mean nothing if not valid."""

    range_m: float
    range_rate_mps: float
    valid: bool


@dataclass(frozen=True, slots=True)
class ClusterWarning:
    """The warner's output for the cluster display (RLRWS_WARNING, once per warning cycle)."""

    value: float
    advised_accel_mps2: float
    diameter: float
    color: str
    status: WarningStatus
    algorithm: str


VehicleFrame = VehicleDynamics | RadarLead | ClusterWarning
