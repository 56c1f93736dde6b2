"""SAE J2735 (2016/2020) UPER codec for the subset the rig needs: MAP, SPaT, BSM.

Public API:
- `decode_frame(bytes) -> Spat | MapData | Bsm`, `encode_frame(msg) -> bytes`
  (`DecodeError`, `UnsupportedMessage`, `EncodeError`);
- typed messages in `rlrws.j2735.messages`;
- canonical JSON (`rlrws.j2735.canonical`), time fields (`rlrws.j2735.timefields`),
  MAP geometry and the rig's MAP builder (`rlrws.j2735.geometry`), map matching
  (`rlrws.j2735.matching`), SPaT -> SignalTiming for the warner (`rlrws.j2735.timing`).
"""

from rlrws.j2735.codec import decode_frame, encode_frame
from rlrws.j2735.errors import DecodeError, EncodeError, UnsupportedMessage
from rlrws.j2735.messages import (
    AllowedManeuvers,
    BrakeApplied,
    BrakeSystemStatus,
    Bsm,
    BsmCore,
    ComputedLane,
    Connection,
    GenericLane,
    IntersectionGeometry,
    IntersectionRef,
    IntersectionState,
    IntersectionStatus,
    LaneDirection,
    MapData,
    Message,
    MovementEvent,
    MovementPhaseState,
    MovementState,
    Node,
    NodeForm,
    PartII,
    Spat,
    SpeedLimit,
    TransmissionState,
)

__all__ = [
    "AllowedManeuvers",
    "BrakeApplied",
    "BrakeSystemStatus",
    "Bsm",
    "BsmCore",
    "ComputedLane",
    "Connection",
    "DecodeError",
    "EncodeError",
    "GenericLane",
    "IntersectionGeometry",
    "IntersectionRef",
    "IntersectionState",
    "IntersectionStatus",
    "LaneDirection",
    "MapData",
    "Message",
    "MovementEvent",
    "MovementPhaseState",
    "MovementState",
    "Node",
    "NodeForm",
    "PartII",
    "Spat",
    "SpeedLimit",
    "TransmissionState",
    "UnsupportedMessage",
    "decode_frame",
    "encode_frame",
]
