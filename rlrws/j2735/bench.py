"""Codec and matcher throughput on the rig's own messages (`python -m rlrws.j2735.bench`).

Rates are messages per second of the process's CPU time, best of a few repeats (other
processes share the machine); map_match_us_p50 is the median of single-call times along an
ingress lane. `compiled_speedup` is the SPaT codec (MessageFrame + SPAT, encode and decode,
range checks included) on the compiled codec over the same on asn1tools, measured in
alternating repeats on the same frames; `j2735_compiled_codec` is 1 where the compiled codec
is built and in use (else the speed-up is about 1).
"""

from __future__ import annotations

import json
import statistics
import time
from collections.abc import Callable, Sequence
from datetime import UTC, datetime
from typing import Any

from rlrws.j2735.codec import decode_frame, encode_frame
from rlrws.j2735.examples import four_leg_map, rig_bsm, rig_spat
from rlrws.j2735.geometry import LocalFrame, ingress_lanes
from rlrws.j2735.matching import MapMatcher
from rlrws.j2735.messages import Spat
from rlrws.j2735.schema import (
    compiled_codec,
    decode_type,
    encode_type,
    reference_decode_type,
    reference_encode_type,
)
from rlrws.j2735.typed_codec import message_to_raw


def _rate_per_s(fn: Callable[[], object], n: int, repeats: int = 3) -> float:
    return _rates_per_s([fn], n, repeats)[0]


def _rates_per_s(fns: Sequence[Callable[[], object]], n: int, repeats: int = 3) -> list[float]:
    """Calls per CPU second of each of `fns`, best of `repeats`, the repeats of all of them
    alternating (so a slow phase of the machine weighs on each alike)."""
    for fn in fns:
        fn()  # warm caches (schema compilation, checkers)
    best = [float("inf")] * len(fns)
    for _ in range(repeats):
        for i, fn in enumerate(fns):
            start = time.process_time()
            for _ in range(n):
                fn()
            best[i] = min(best[i], time.process_time() - start)
    return [n / b for b in best]


Codec = tuple[Callable[[str, Any], bytes], Callable[[str, bytes], Any]]


def _spat_round_trip(codec: Codec, spat: Spat) -> Callable[[], bytes]:
    """One SPaT encoded into its MessageFrame and decoded back, on `codec`'s raw functions."""
    encode, decode = codec
    _, value = message_to_raw(spat)

    def run() -> bytes:
        frame = encode("MessageFrame", {"messageId": 19, "value": encode("SPAT", value)})
        decode("SPAT", decode("MessageFrame", frame)["value"])
        return frame

    return run


def _compiled_figures(spat: Spat) -> dict[str, float]:
    compiled = _spat_round_trip((encode_type, decode_type), spat)
    reference = _spat_round_trip((reference_encode_type, reference_decode_type), spat)
    if compiled() != reference():
        raise AssertionError("the compiled codec's SPaT frame differs from asn1tools'")
    compiled_rate, reference_rate = _rates_per_s([compiled, reference], 1000, repeats=5)
    return {
        "j2735_compiled_codec": float(compiled_codec("SPAT") is not None),
        "j2735_spat_codec_compiled_per_s": compiled_rate,
        "j2735_spat_codec_reference_per_s": reference_rate,
        "compiled_speedup": compiled_rate / reference_rate,
    }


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
        **_compiled_figures(spat),
    }


if __name__ == "__main__":
    print(json.dumps(run_j2735_bench(), indent=1))
