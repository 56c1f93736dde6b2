"""Faults of the on-board unit and the vehicle network it simulates.

An OBU kind is applied in `obu-sim` before anything is encoded or relayed. The interface
(`ObuFault`) has one hook per thing the OBU does; a kind overrides the hooks it changes and
acts inside its window only (`FaultSpec.active`), so without faults the OBU emits what it
emitted before.

- `hears(now_s, rsu_distance_m)`: whether a frame heard over the air at `now_s`, with the ego
  `rsu_distance_m` from the RSU (None: no ego position), reaches the OBU at all.
"""

from __future__ import annotations

from pydantic import Field

from rlrws.messages.faults import FaultKind, FaultKinds, FaultParams, FaultSpec


class ObuFault:
    """The interface of an OBU kind, built as `cls(spec, params)`; the defaults change
    nothing."""

    def __init__(
        self, spec: FaultSpec, params: FaultParams | None = None, _context: object = None
    ) -> None:
        self.spec = spec

    def hears(self, now_s: float, rsu_distance_m: float | None) -> bool:
        return True


class RangeLimitParams(FaultParams):
    range_m: float = Field(150.0, gt=0, description="the RSU is heard only this close")


class RangeLimit(ObuFault):
    """The air link's reach cut to `range_m` (an RSU antenna or radio degraded, an obstruction):
    frames heard farther from the RSU are dropped by the receiver, the one end that knows the
    distance."""

    def __init__(self, spec: FaultSpec, p: RangeLimitParams, _context: object = None) -> None:
        super().__init__(spec, p)
        self.range_m = p.range_m

    def hears(self, now_s: float, rsu_distance_m: float | None) -> bool:
        if not self.spec.active(now_s):
            return True
        return rsu_distance_m is not None and rsu_distance_m <= self.range_m


OBU_KINDS = FaultKinds(
    [
        FaultKind(
            "range-limit",
            "obu",
            RangeLimitParams,
            RangeLimit,
            "air frames dropped while the ego is farther than range_m from the RSU",
        ),
    ]
)
"""Every OBU kind."""
