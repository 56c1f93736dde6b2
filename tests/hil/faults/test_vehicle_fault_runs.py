"""GNSS, CAN and clock faults through the real processes: one lockstep run of
`examples/faults/vehicle-defects.toml` (thirteen OBU faults in turn, 2 s each, 2 s apart),
judged from its recording: each fault shows in what obu-sim sent in its window and only
there, and the warner's warnings show what it detected and how it recovered.

Every kind is also checked in-process on the OBU's real frames
(`tests/obu_sim/test_obu_vehicle_faults.py`) and for its detection
(`tests/rlrws/app/test_vehicle_fault_detection.py`).
"""

from __future__ import annotations

import bisect
import json
import math
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from mcap.reader import make_reader
from support.lockstep_runs import run_ok, warm_run_fn
from support.recordings import decoded_recording
from support.shared_runs import SharedRuns

from hil.run.fault_run import run_with_fault
from hil.scenarios import load_scenario
from rlrws.j2735.geometry import LocalFrame

pytestmark = pytest.mark.hil
EXAMPLE = Path(__file__).parents[3] / "examples" / "faults" / "vehicle-defects.toml"
SCENARIO = load_scenario(EXAMPLE)
WINDOWS = {f.kind: (f.start_s, f.end_s) for f in SCENARIO.fault_specs()}
TRUTH_PERIOD_S = 0.1


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("vehicle-faults")
    run_ok(SCENARIO, out)
    return out


def _messages(run_dir: Path, topic: str) -> Iterator[dict[str, Any]]:
    with decoded_recording(run_dir).open("rb") as stream:
        for _schema, _channel, msg in make_reader(stream).iter_messages(topics=[topic]):
            yield json.loads(msg.data)


def _in(kind: str, t_s: float) -> bool:
    start, end = WINDOWS[kind]
    return start <= t_s < end


class Truth:
    """The ego's truth the OBU had at a time (the latest sample at or before it)."""

    def __init__(self, run_dir: Path) -> None:
        samples = [
            (m["created_s"], m["message"]) for m in _messages(run_dir, "/rig/truth/vehicles")
        ]
        self.t_s = [t for t, _ in samples]
        self.samples = [s for _, s in samples]

    def at(self, t_s: float) -> dict[str, Any]:
        return self.samples[bisect.bisect_right(self.t_s, t_s + 1e-9) - 1]


@pytest.fixture(scope="module")
def truth(run_dir: Path) -> Truth:
    return Truth(run_dir)


@pytest.fixture(scope="module")
def fixes(run_dir: Path, truth: Truth) -> list[dict[str, float]]:
    """Each ego BSM: when made, its error from the truth (east, north), time and speed."""
    out = []
    for m in _messages(run_dir, "/obu-sim/obu/gnss"):
        core = m["message"]["value"]["BasicSafetyMessage"]["coreData"]
        ego = truth.at(m["created_s"])["ego"]
        east, north = LocalFrame(ego["lat_deg"], ego["lon_deg"]).to_xy(
            core["lat"] / 1e7, core["long"] / 1e7
        )
        out.append(
            {
                "t_s": m["created_s"],
                "east_m": east,
                "north_m": north,
                "lat": core["lat"],
                "long": core["long"],
                "ahead_ms": (core["secMark"] - round(m["created_s"] * 1000)) % 60_000,
                "speed": core["speed"],
            }
        )
    return out


@pytest.fixture(scope="module")
def can_frames(run_dir: Path, truth: Truth) -> dict[str, list[dict[str, Any]]]:
    """obu-sim's CAN frames by name, each with its true ego speed and lead."""
    out: dict[str, list[dict[str, Any]]] = {"VEHICLE_DYNAMICS": [], "RADAR_LEAD": []}
    for m in _messages(run_dir, "/obu-sim/can/vehicle"):
        msg, sample = m["message"], truth.at(m["created_s"])
        out[msg["name"]].append(
            {
                "t_s": m["created_s"],
                "stamp_s": msg["timestamp"],
                **msg["signals"],
                "true_speed": sample["ego"]["speed_mps"],
                "lead": sample["lead"],
            }
        )
    return out


def _error_m(f: dict[str, float]) -> float:
    return math.hypot(f["east_m"], f["north_m"])


def test_gnss_faults_show_in_the_fixes_in_their_windows_only(fixes: list[dict[str, float]]) -> None:
    position_faults = ("gnss-noise", "gnss-freeze", "gnss-jump", "gnss-bias")
    for f in fixes:
        if not any(_in(k, f["t_s"]) for k in position_faults):
            assert _error_m(f) < 0.6, f  # the receiver's own 0.1 m noise
    # noise: 1 m more per axis
    noisy = [_error_m(f) for f in fixes if _in("gnss-noise", f["t_s"])]
    assert len(noisy) == 20 and sum(noisy) / len(noisy) > 0.6
    # freeze: one position for 2 s while the ego drives on
    frozen = [(f["lat"], f["long"]) for f in fixes if _in("gnss-freeze", f["t_s"])]
    assert len(frozen) == 20 and len(set(frozen)) == 1
    # jump: 30 m east; bias: 3 m ahead (north) and 0.5 m right (east)
    for f in fixes:
        if _in("gnss-jump", f["t_s"]):
            assert f["east_m"] == pytest.approx(30.0, abs=0.6), f
        if _in("gnss-bias", f["t_s"]):
            assert (f["north_m"], f["east_m"]) == pytest.approx((3.0, 0.5), abs=0.6), f
    # outage: no fix at all
    times = [f["t_s"] for f in fixes]
    assert not [t for t in times if _in("gnss-outage", t)]
    start, end = WINDOWS["gnss-outage"]
    assert start - 0.1 in [round(t, 1) for t in times] and end in [round(t, 1) for t in times]


def test_clock_offsets_show_in_the_bsm_time_and_the_can_stamps_in_their_windows_only(
    fixes: list[dict[str, float]], can_frames: dict[str, list[dict[str, Any]]]
) -> None:
    for f in fixes:
        expected = 2000 if _in("gnss-clock-offset", f["t_s"]) else 0
        expected = 60_000 - 3000 if _in("vehicle-clock-offset", f["t_s"]) else expected
        assert f["ahead_ms"] == expected, f
    for frames in can_frames.values():
        for c in frames:
            ahead = -3.0 if _in("vehicle-clock-offset", c["t_s"]) else 0.0
            assert c["stamp_s"] - c["t_s"] == pytest.approx(ahead, abs=1e-6), c


def test_can_faults_show_in_wheel_speed_in_their_windows_only(
    can_frames: dict[str, list[dict[str, Any]]],
) -> None:
    dynamics = can_frames["VEHICLE_DYNAMICS"]
    for c in dynamics:
        error = c["WheelSpeed"] - c["true_speed"]
        if _in("can-speed-bias", c["t_s"]):
            assert error == pytest.approx(4.0, abs=0.011), c
        elif _in("can-speed-scale", c["t_s"]):
            assert c["WheelSpeed"] == pytest.approx(1.05 * c["true_speed"], abs=0.011), c
        elif not _in("can-stale", c["t_s"]):
            assert error == pytest.approx(0.0, abs=0.006), c
    assert not [c for c in dynamics if _in("can-dropout", c["t_s"])]
    stale = [c for c in dynamics if _in("can-stale", c["t_s"])]
    assert len(stale) == 100 and len({c["WheelSpeed"] for c in stale}) == 1  # 50 Hz, one value
    before = [c for c in dynamics if c["t_s"] < WINDOWS["can-stale"][0]]
    assert stale[0]["WheelSpeed"] == before[-1]["WheelSpeed"]  # the last value, held


def test_radar_faults_show_in_radar_lead_in_their_windows_only(
    can_frames: dict[str, list[dict[str, Any]]],
) -> None:
    radar = can_frames["RADAR_LEAD"]
    assert not [c for c in radar if _in("radar-dropout", c["t_s"])]
    start, end = WINDOWS["radar-dropout"]
    assert [c for c in radar if start - 1.0 <= c["t_s"] < start]
    assert [c for c in radar if end <= c["t_s"] < end + 1.0]
    for c in radar:
        if _in("radar-ghost", c["t_s"]):
            assert (c["LeadRange"], c["LeadRangeRate"], c["LeadValid"]) == (8.0, 0.0, 1), c
        else:  # the real lead, as the truth has it
            assert c["lead"] is not None and c["LeadRange"] == pytest.approx(
                c["lead"]["gap_m"], abs=0.006
            ), c
    assert len([c for c in radar if _in("radar-ghost", c["t_s"])]) == 40  # 20 Hz


DETECTED = {
    "gnss-freeze": "frozen",
    "gnss-clock-offset": "clock offset",
    "can-speed-bias": "CAN speed",
    "gnss-outage": "stale: gnss",
    "vehicle-clock-offset": "clock offset",
}
"""The faults the warner sees while the ego approaches with SPaT, by a word of the reason."""
WARN_PERIOD_S = 1.0
PREDICT_PERIOD_S = 0.2
# the next prediction (an alarm) or warning, the fix's latency, GNSS's age limit
DEGRADED_S = PREDICT_PERIOD_S + 0.15 + 0.5
RECOVERED_S = WARN_PERIOD_S + 0.15 + 0.5


def test_the_warner_degrades_in_each_detected_window_uncoloured_and_recovers(
    run_dir: Path,
) -> None:
    warnings = [m["message"] for m in _messages(run_dir, "/rlrws-warner/warner/warning")]
    for w in warnings:
        if w["status"] == "degraded":
            assert w["color"] == "none", w
    for kind, word in DETECTED.items():
        start, end = WINDOWS[kind]
        inside = [w for w in warnings if start < w["t_s"] < end + WARN_PERIOD_S]
        degraded = [w for w in inside if w["status"] == "degraded"]
        before = [w for w in warnings if w["t_s"] <= start]
        # degraded already when it starts (gnss-freeze: the MAP is not in yet), the warner
        # issues no alarm: the status stays degraded
        already = bool(before) and before[-1]["status"] == "degraded"
        assert degraded and (already or degraded[0]["t_s"] <= start + DEGRADED_S), kind
        assert [w["status"] for w in inside[: len(degraded)]] == ["degraded"] * len(degraded)
        assert all(word in w["reason"] for w in degraded), (kind, [w["reason"] for w in degraded])
        after = [w for w in warnings if end < w["t_s"] <= end + RECOVERED_S]
        assert after and after[-1]["status"] == "ok", (kind, after)
    # between them, while the ego approaches with SPaT, nothing else degrades it
    windows = [(WINDOWS[k][0], WINDOWS[k][1] + WARN_PERIOD_S) for k in DETECTED]
    for w in warnings:
        if 13.0 <= w["t_s"] <= 40.0 and w["status"] == "degraded":
            assert any(a <= w["t_s"] <= b for a, b in windows), w


@pytest.fixture(scope="module")
def clean_single_red(shared_runs: SharedRuns) -> dict[str, Any]:
    out = shared_runs.run_ok("single-red").out_dir
    return json.loads((out / "metrics.json").read_text())


def _faulty_single_red(tmp_path: Path, kind: str, params: dict[str, Any]) -> dict[str, Any]:
    outcome = run_with_fault(
        "single-red", kind, 0.0, params=params, out_dir=tmp_path / kind, run_fn=warm_run_fn()
    )
    assert outcome["detected"] is False  # degraded only before SPaT arrives, as without it
    return json.loads((tmp_path / kind / "metrics.json").read_text())


def test_a_plausible_gnss_bias_is_not_detected_and_moves_the_stop(
    clean_single_red: dict[str, Any], tmp_path: Path
) -> None:
    """3 m ahead along the lane: the warner's stop bar is 3 m nearer, the ego stops 3 m
    earlier and the scores count the extra warning as nuisance."""
    faulty = _faulty_single_red(tmp_path, "gnss-bias", {"along_m": 3.0})
    assert faulty["stop_gap_m"] - clean_single_red["stop_gap_m"] == pytest.approx(3.0, abs=0.5)
    quality, clean = faulty["warning_quality"], clean_single_red["warning_quality"]
    assert quality["nuisance_s"] > clean["nuisance_s"]


def test_a_speed_scale_of_a_few_percent_is_not_detected_and_changes_the_outcome(
    clean_single_red: dict[str, Any], tmp_path: Path
) -> None:
    """WheelSpeed 5 % high: within the CAN/GNSS tolerance, so the warner plans on it; the
    warning and the stop differ from the clean run's (the ego still stops before the bar: at
    rest on red the warner holds it)."""
    faulty = _faulty_single_red(tmp_path, "can-speed-scale", {"factor": 1.05})
    changed = {
        k
        for k in ("stopped_before_bar", "stop_gap_m", "peak_decel_mps2", "warning_max")
        if faulty[k] != clean_single_red[k]
    }
    assert {"stop_gap_m", "warning_max"} <= changed, changed
    assert (
        faulty["warning_quality"]["nuisance_s"] > clean_single_red["warning_quality"]["nuisance_s"]
    )
