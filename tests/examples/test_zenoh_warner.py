"""The example warner of `examples/zenoh_warner` (zenoh and the standard library only): its
UPER decoding against the project's codec and the public interop vectors, its warning rules,
and runs of it as the rig's device under test in realtime and in lockstep."""

from __future__ import annotations

import ast
import importlib.util
import json
import sys
from datetime import UTC, datetime, timedelta
from pathlib import Path

import pytest
from support.j2735_testdata import expected_json, frame_table, needs_interop, sample_bytes
from support.lockstep_runs import warm_run_fn

from hil.scenarios import load_scenario
from rlrws.j2735.codec import encode_frame
from rlrws.j2735.examples import rig_bsm, rig_spat

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "zenoh_warner" / "warner.py"
PHASES = {
    "unavailable": 0,
    "dark": 1,
    "stop-Then-Proceed": 2,
    "stop-And-Remain": 3,
    "pre-Movement": 4,
    "permissive-Movement-Allowed": 5,
    "protected-Movement-Allowed": 6,
    "permissive-clearance": 7,
    "protected-clearance": 8,
    "caution-Conflicting-Traffic": 9,
}


def _load():
    spec = importlib.util.spec_from_file_location("zenoh_example_warner", EXAMPLE)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # dataclasses look their module up
    spec.loader.exec_module(module)
    return module


w = _load()


def test_the_example_imports_only_zenoh_and_the_standard_library() -> None:
    tree = ast.parse(EXAMPLE.read_text())
    roots = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            roots |= {alias.name.split(".")[0] for alias in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module:
            roots.add(node.module.split(".")[0])
    assert roots - set(sys.stdlib_module_names) - {"__future__"} == {"zenoh"}


def test_it_decodes_the_rigs_spat_as_the_projects_codec_encodes_it() -> None:
    utc = datetime(2026, 6, 1, 12, 59, 55, tzinfo=UTC)
    msg_id, inner = w.message_frame(encode_frame(rig_spat(utc)))
    assert msg_id == 19
    spat = w.decode_spat(inner)
    assert sorted(spat.movements) == list(range(1, 9))
    assert spat.movements[2].states[0][0] == 6 and spat.movements[1].states[0][0] == 3
    # the green ends 12 s after the stamp, across the hour: the SPaT's own moy resolves it
    remaining = w._remaining_s(spat, spat.movements[2].states[0][1], utc + timedelta(seconds=2))
    assert remaining == pytest.approx(10.0, abs=0.051)


def test_it_decodes_the_bsm_core_of_the_rigs_gnss_frame() -> None:
    msg_id, inner = w.message_frame(encode_frame(rig_bsm()))
    fix = w.decode_bsm_core(inner)
    core = rig_bsm().core
    assert msg_id == 20
    assert fix.lat_deg == pytest.approx(core.lat_deg, abs=1e-7)
    assert fix.lon_deg == pytest.approx(core.lon_deg, abs=1e-7)
    assert fix.speed_mps == pytest.approx(core.speed_mps, abs=0.01)
    assert fix.heading_deg == pytest.approx(core.heading_deg, abs=0.0125)


@needs_interop
@pytest.mark.parametrize("name", sorted(n for n in frame_table() if n.startswith("SPAT")))
def test_it_decodes_deployed_spats_as_asn1_expects(name: str) -> None:
    frame = sample_bytes(name)[: frame_table()[name]]
    msg_id, inner = w.message_frame(frame)
    assert msg_id == 19
    first = expected_json(name)["value"]["SPAT"]["intersections"][0]
    try:
        spat = w.decode_spat(inner)
    except w.UperError as err:  # a part this example does not read: refused by name
        assert "not supported" in str(err)
        return
    assert spat.moy == first.get("moy")
    assert spat.dsecond_ms == first.get("timeStamp")
    for state in first["states"]:
        event = state["state-time-speed"][0]
        timing = event.get("timing", {})
        end = timing.get("likelyTime", timing.get("minEndTime"))
        assert spat.movements[state["signalGroup"]].states[0] == (PHASES[event["eventState"]], end)


@needs_interop
@pytest.mark.parametrize("name", sorted(n for n in frame_table() if n.startswith("BSM")))
def test_it_decodes_deployed_bsms_as_asn1_expects(name: str) -> None:
    frame = sample_bytes(name)[: frame_table()[name]]
    msg_id, inner = w.message_frame(frame)
    assert msg_id == 20
    core = expected_json(name)["value"]["BasicSafetyMessage"]["coreData"]
    if core["lat"] == 900000001 or core["long"] == 1800000001:
        with pytest.raises(w.UperError, match="position unavailable"):
            w.decode_bsm_core(inner)
        return
    fix = w.decode_bsm_core(inner)
    assert (round(fix.lat_deg * 1e7), round(fix.lon_deg * 1e7)) == (core["lat"], core["long"])
    assert fix.speed_mps == (None if core["speed"] == 8191 else pytest.approx(core["speed"] * 0.02))


def test_a_truncated_frame_is_refused_by_name() -> None:
    frame = encode_frame(rig_spat(datetime(2026, 6, 1, 12, tzinfo=UTC)))
    with pytest.raises(w.UperError, match="ends early"):
        w.decode_spat(w.message_frame(frame)[1][:5])


APPROACH = w.Approach(42.0, -83.0, 0.0, 2, 1.6)  # northbound, the bar at (42, -83)


def _inputs(gap_m: float, speed_mps: float, phase: int, remaining_s: float) -> object:
    utc = datetime(2026, 6, 1, 12, tzinfo=UTC)
    mark = round(remaining_s * 10)
    spat = w.Spat(utc.minute + 60 * (24 * 151 + 12), 0, {2: w.Movement(2, [(phase, mark)])})
    state = w.Inputs()
    state.spat, state.spat_at_s = spat, 0.0
    lat = 42.0 - gap_m / w.EARTH_M * 180.0 / 3.141592653589793
    state.fix, state.fix_at_s = w.Fix(lat, -83.0, speed_mps, 0.0), 0.0
    return state, utc


def test_a_red_ahead_asks_for_the_stop_and_never_for_acceleration() -> None:
    state, utc = _inputs(gap_m=53.0, speed_mps=10.0, phase=3, remaining_s=20.0)
    out = w.warning(0.0, utc, state, [APPROACH])
    assert out["status"] == "ok" and out["value"] == pytest.approx(20 * 100 / 100, rel=0.01)
    assert out["advised_accel_mps2"] <= 0.0


def test_a_green_that_lasts_gives_a_green_without_advice() -> None:
    state, utc = _inputs(gap_m=50.0, speed_mps=10.0, phase=6, remaining_s=20.0)
    out = w.warning(0.0, utc, state, [APPROACH])
    assert (out["status"], out["color"], out["value"]) == ("ok", "green", 0.0)


@pytest.mark.parametrize(
    ("gap_m", "spat_age_s", "status"),
    [(-2.0, 0.0, "passed"), (50.0, 1.5, "degraded")],
)
def test_past_the_bar_or_a_stale_spat_is_never_coloured(
    gap_m: float, spat_age_s: float, status: str
) -> None:
    state, utc = _inputs(gap_m=gap_m, speed_mps=10.0, phase=3, remaining_s=20.0)
    state.fix_at_s = spat_age_s  # the fix is fresh
    out = w.warning(spat_age_s, utc + timedelta(seconds=spat_age_s), state, [APPROACH])
    assert (out["status"], out["color"], out["advised_accel_mps2"]) == (status, "none", 0.0)


def _run_example(tmp_path: Path, mode: str, duration_s: float):
    # the OBU hears the RSU from the start (the scenario's 500 m range: only from t = 13 s)
    update = {"duration_s": duration_s, "v2x_range_m": 5000.0}
    scenario = load_scenario("single-red").model_copy(update=update)
    return warm_run_fn()(
        scenario,
        warner="rlrws",
        driver=None,
        mode=mode,
        seed=None,
        out_dir=tmp_path,
        dut_core=False,
        warner_cmd=f"{sys.executable} {EXAMPLE} --period 0.5",
        dut_timeout_s=10.0,
    )


def _warnings(tmp_path: Path) -> list[dict[str, str]]:
    lines = (tmp_path / "warnings.csv").read_text().splitlines()
    head = lines[0].split(",")
    return [dict(zip(head, line.split(","), strict=True)) for line in lines[1:]]


@pytest.mark.hil
@pytest.mark.parametrize("mode", ["lockstep", "realtime"])
def test_the_example_is_the_device_under_test_of_the_rig(tmp_path: Path, mode: str) -> None:
    result = _run_example(tmp_path, mode, duration_s=6.0)
    assert result.ok, result.error
    rows = _warnings(tmp_path)
    assert len(rows) >= 6  # one each 0.5 s from t = 0 (realtime: from its start)
    assert {row["status"] for row in rows} >= {"ok"}
    # single-red: a stop is needed, and asked for; nothing is coloured without advice
    assert any(float(row["u"]) > 0 and row["status"] == "ok" for row in rows)
    assert all(row["color"] == "none" for row in rows if row["status"] != "ok")
    assert result.metrics["warner"] == "external"
    if mode == "lockstep":  # the grants' times, to the 0.5 s tick
        assert [float(r["t_s"]) for r in rows[:3]] == [0.0, 0.5, 1.0]


@pytest.mark.hil
def test_the_example_in_lockstep_is_deterministic(tmp_path: Path) -> None:
    first = _run_example(tmp_path / "a", "lockstep", duration_s=4.0)
    second = _run_example(tmp_path / "b", "lockstep", duration_s=4.0)
    assert first.ok and second.ok, (first.error, second.error)
    csv = "warnings.csv"
    assert (tmp_path / "a" / csv).read_bytes() == (tmp_path / "b" / csv).read_bytes()
    assert json.loads((tmp_path / "a" / "metrics.json").read_text()) == json.loads(
        (tmp_path / "b" / "metrics.json").read_text()
    )


@pytest.mark.parametrize(
    ("body", "why"),
    [
        ({"connect": {"endpoints": ["tcp/10.0.0.1:7447"]}}, "loopback"),
        (
            {"connect": {"endpoints": ["tcp/127.0.0.1:7447"]}, "listen": {"endpoints": ["x"]}},
            "loopback",
        ),
        ({"connect": {"endpoints": ["tcp/127.0.0.1:7447"]}}, "multicast"),
    ],
)
def test_the_example_refuses_a_config_that_leaves_loopback(
    tmp_path: Path, body: dict, why: str
) -> None:
    path = tmp_path / "zenoh.json"
    path.write_text(json.dumps(body))
    with pytest.raises(SystemExit, match=why):
        w.loopback_config(str(path))
