"""`[[flows]]`: traffic of a scenario given as a rate, with a share of connected vehicles.

A flow sends vehicles straight through from one leg, in each of its lanes, at
`vehicles_per_hour` per lane between `begin_s` and `end_s` (default: the end of the run).
Departures are a Poisson process per lane: exponential headways drawn from a random stream of
its own, named by the scenario's seed, the flow's place in the list and the lane. Each vehicle
draws one more number from the same stream, and is connected (its BSMs reach the warner, as a
listed vehicle's with `connected = true`) when that number is below `connected_share`.

So the same scenario and seed give the same vehicles, departures and connected set, written
as explicit vehicles into the run's route file (SUMO's own `<flow>` would draw from SUMO's
random stream, shared with Krauss's dawdling, and would not say which vehicle is connected).
Every vehicle draws its two numbers whatever the share, so changing `connected_share` changes
which vehicles are connected and nothing else: the traffic is the same at every penetration,
and a vehicle connected at a share stays connected at every higher one.
"""

from __future__ import annotations

import random
from dataclasses import dataclass

from pydantic import Field, field_validator, model_validator

from hil.scenarios.vehicle_params import KraussParams, LaneIndex, LegName, StrictModel

FLOW_ID_PATTERN = r"^[A-Za-z0-9_-]+$"
"""No dot: a flow vehicle's id is `<flow id>.<lane>.<n>`, unambiguous with this."""
MAX_VEHICLES_PER_HOUR = 3600.0
"""Per lane: one a second, beyond the capacity of any lane (about 2000 at 24.6 m/s)."""


class FlowSpec(StrictModel):
    """One flow: vehicles per hour per lane from one leg, a share of them connected."""

    id: str | None = Field(
        None, pattern=FLOW_ID_PATTERN, description="prefix of its vehicles' ids; default flow<n>"
    )
    leg: LegName = "south"
    lanes: tuple[LaneIndex, ...] = Field((0,), min_length=1)
    vehicles_per_hour: float = Field(gt=0, le=MAX_VEHICLES_PER_HOUR, description="per lane")
    connected_share: float = Field(0.0, ge=0, le=1, description="the share that sends BSMs")
    begin_s: float = Field(0.0, ge=0)
    end_s: float | None = Field(None, gt=0, description="default: the end of the run")
    krauss: KraussParams = KraussParams()

    @field_validator("lanes")
    @classmethod
    def _distinct(cls, lanes: tuple[int, ...]) -> tuple[int, ...]:
        if len(set(lanes)) != len(lanes):
            raise ValueError(f"lanes must be distinct, got {list(lanes)}")
        return lanes

    @model_validator(mode="after")
    def _window(self) -> FlowSpec:
        if self.end_s is not None and self.end_s <= self.begin_s:
            raise ValueError(f"end_s {self.end_s} must be after begin_s {self.begin_s}")
        return self


@dataclass(frozen=True, slots=True)
class FlowVehicle:
    """One vehicle of a flow: it enters at the start of its leg's lane at `depart_s`."""

    id: str
    flow_id: str
    leg: str
    lane: int
    depart_s: float  # rounded to the millisecond, as written into the route file
    connected: bool


def flow_ids(flows: list[FlowSpec]) -> list[str]:
    """Each flow's id: the given one, else `flow<n>` (1-based place in the list)."""
    return [f.id or f"flow{n}" for n, f in enumerate(flows, start=1)]


def flow_stream(seed: int, flow_index: int, lane: int) -> random.Random:
    """The random stream of one lane of one flow: a function of the seed and of nothing that
    SUMO or another flow draws (Python's Mersenne Twister, seeded from a string by SHA-512:
    the same numbers on every platform and Python version)."""
    return random.Random(f"rlrws-hil/flows/{seed}/{flow_index}/{lane}")


def flow_vehicles(flows: list[FlowSpec], seed: int, duration_s: float) -> list[FlowVehicle]:
    """Every vehicle of `flows` for a run of `duration_s` with `seed`, by flow, lane, time."""
    out: list[FlowVehicle] = []
    for index, (flow, fid) in enumerate(zip(flows, flow_ids(flows), strict=True)):
        end_s = min(flow.end_s if flow.end_s is not None else duration_s, duration_s)
        rate_per_s = flow.vehicles_per_hour / 3600.0
        for lane in flow.lanes:
            stream = flow_stream(seed, index, lane)
            t_s = flow.begin_s
            n = 0
            while True:
                t_s += stream.expovariate(rate_per_s)
                connected = stream.random() < flow.connected_share
                if t_s >= end_s:
                    break
                n += 1
                out.append(
                    FlowVehicle(f"{fid}.{lane}.{n}", fid, flow.leg, lane, round(t_s, 3), connected)
                )
    return out
