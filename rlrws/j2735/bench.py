"""Codec and matcher throughput on the rig's own messages (`python -m rlrws.j2735.bench`).

Rates are messages per second on one core, best of a few repeats (other processes share the
machine); map_match_us_p50 is the median of single-call times along an ingress lane.
"""

from __future__ import annotations

import json
import statistics
import time
from collections.abc import Callable
from datetime import UTC, datetime

from rlrws.j2735.codec import decode_frame, encode_frame
from rlrws.j2735.examples import four_leg_map, rig_bsm, rig_spat
from rlrws.j2735.geometry import LocalFrame, ingress_lanes
from rlrws.j2735.matching import MapMatcher


def _rate_per_s(fn: Callable[[], object], n: int, repeats: int = 3) -> float:
    fn()  # warm caches (schema compilation, checkers)
    best = float("inf")
    for _ in range(repeats):
        start = time.perf_counter()
        for _ in range(n):
            fn()
        best = min(best, time.perf_counter() - start)
    return n / best


def _match_p50_us(n: int = 2000) -> float:
    map_data = four_leg_map()
    matcher = MapMatcher(map_data)
    geometry = map_data.intersections[0]
    lane = ingress_lanes(geometry)[0]
    frame = LocalFrame(geometry.ref_lat_deg or 0.0, geometry.ref_lon_deg or 0.0)
    (x0, y0), (x1, y1) = lane.points_xy[0], lane.points_xy[-1]
    fixes = [frame.to_latlon(x0 + (x1 - x0) * i / n, y0 + (y1 - y0) * i / n) for i in range(n)]
    heading = 180.0  # the first leg is north of the centre: vehicles drive south
    samples = []
    for lat, lon in fixes:
        start = time.perf_counter_ns()
        matcher.match(lat, lon, heading)
        samples.append((time.perf_counter_ns() - start) / 1000.0)
    return statistics.median(samples)


def run_j2735_bench() -> dict[str, float]:
    spat = rig_spat(datetime(2026, 12, 14, 21, 30, 5, 250_000, tzinfo=UTC))
    spat_bytes = encode_frame(spat)
    map_bytes = encode_frame(four_leg_map())
    bsm_bytes = encode_frame(rig_bsm())
    return {
        "j2735_spat_decode_per_s": _rate_per_s(lambda: decode_frame(spat_bytes), 2000),
        "j2735_spat_encode_per_s": _rate_per_s(lambda: encode_frame(spat), 2000),
        "j2735_map_decode_per_s": _rate_per_s(lambda: decode_frame(map_bytes), 300),
        "j2735_bsm_decode_per_s": _rate_per_s(lambda: decode_frame(bsm_bytes), 3000),
        "map_match_us_p50": _match_p50_us(),
    }


if __name__ == "__main__":
    print(json.dumps(run_j2735_bench(), indent=1))
