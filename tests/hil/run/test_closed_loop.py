"""The HIL suite in CI: every built-in scenario end to end with real processes.

The suite's machinery in lockstep, each run once per test session (`Suite`): the proposed
warner on every built-in scenario, plus the comparison runs the reproduction targets need (the
baseline where the paper compares warning times, the SUMO default on single-red, the red
runner); `rlrws-hil suite` runs the full matrix. The tests then judge the outcomes. Each run
starts the recorder, rsu-sim, obu-sim and the unmodified rlrws-warner as separate processes and
talks to them only over the bus.
"""

from __future__ import annotations

import base64
import json
import os
import shutil
import threading
import time
from dataclasses import replace
from pathlib import Path
from typing import Any

import jsonschema
import psutil
import pytest
from mcap.reader import make_reader
from support.foxglove_schemas import protobuf_message, schema_at
from support.lockstep_runs import run_ok, warm_run_fn
from support.shared_runs import SharedRuns

from hil.recordings.sumo_replay import compare
from hil.run.cpus import affinity_of
from hil.run.rig import RunResult, run_scenario
from hil.scenarios import BUILTIN_SCENARIOS, load_scenario
from hil.scenarios.flows import flow_vehicles
from hil.scenarios.model import Scenario
from hil.sim.trajectory import read_trajectory
from hil.suite.matrix import (
    BASELINE,
    PROPOSED,
    RED_RUNNER,
    SUMO_DEFAULT,
    RunOutcome,
    execute_run,
    plan_suite,
)
from hil.suite.targets import evaluate_targets
from obu_sim.bsm import temp_id
from rlrws.bus import mcap_format
from rlrws.bus.recording_views import ensure_decoded, is_decoded, is_whole
from rlrws.j2735 import Bsm, decode_frame

pytestmark = pytest.mark.hil
SCHED_BATCH = hasattr(os, "SCHED_BATCH")


RECORDED = "flow-red"
"""The suite run whose recording a test below reads (its raw channels)."""


def _run_for_tests(scenario: Scenario, **options: Any) -> RunResult:
    """`run_scenario` as the suite calls it, with a recorder only for `RECORDED` and no
    figures: the recorder observes from outside the lockstep barrier and the figure is drawn
    after the metrics, so the results are those of `make suite`, at about 2 s less a run;
    started warm, as the suite's."""
    return warm_run_fn()(scenario, record=scenario.name == RECORDED, figure=False, **options)


COMPARISONS = (
    ("single-red", SUMO_DEFAULT),
    ("single-red", BASELINE),
    ("single-green-to-red", BASELINE),
    ("platoon-green-to-red", BASELINE),
    ("single-red", RED_RUNNER),
)


class Suite:
    """The suite's runs by scenario and variant, each run when a test first asks for it
    (`support.shared_runs`): the runs of one suite spread over the test session's workers,
    and a test that judges them all reads those that others made."""

    def __init__(self, runs: SharedRuns) -> None:
        self.runs = runs
        specs = plan_suite(
            BUILTIN_SCENARIOS, runs.root, mode="lockstep", variants=(PROPOSED,), extra=COMPARISONS
        )
        self.specs = {(spec.scenario, spec.variant.name): spec for spec in specs}

    def __getitem__(self, key: tuple[str, str]) -> RunOutcome:
        spec = self.specs[key]

        def make(folder: Path) -> RunOutcome:
            return execute_run(
                replace(spec, out_dir=folder), load_scenario(spec.scenario), _run_for_tests
            )

        return self.runs.get("suite-{}-{}".format(*key), make)

    def items(self) -> list[tuple[tuple[str, str], RunOutcome]]:
        return [(key, self[key]) for key in self.specs]

    def values(self) -> list[RunOutcome]:
        return [outcome for _key, outcome in self.items()]


@pytest.fixture(scope="session")
def suite(shared_runs: SharedRuns) -> Suite:
    """Session-scoped, so that the tests of single runs go to any worker."""
    return Suite(shared_runs)


def test_every_run_completes(suite: Suite) -> None:
    failed = {k: o.error for k, o in suite.items() if not o.ok}
    assert not failed, failed


@pytest.mark.parametrize("scenario", BUILTIN_SCENARIOS)
def test_proposed_warner_passes_acceptance(suite: Suite, scenario: str) -> None:
    outcome = suite[(scenario, "proposed")]
    assert outcome.ok, outcome.error
    assert outcome.metrics is not None
    assert outcome.metrics["red_light_violation"] is False
    assert outcome.metrics["collision"] is False
    assert outcome.acceptance_passed, outcome.failure()


def test_red_runner_is_caught(suite: Suite) -> None:
    outcome = suite[("single-red", "red-runner")]
    assert outcome.ok, outcome.error
    assert outcome.metrics is not None
    assert outcome.metrics["red_light_violation"] is True


def test_reproduction_targets(suite: Suite) -> None:
    targets = evaluate_targets(list(suite.values()))
    assert targets
    failed = [f"{t.name}: {t.value} (limit {t.limit})" for t in targets if not t.passed]
    assert not failed, "\n".join(failed)


def test_warner_decisions_use_fresh_spat(suite: Suite) -> None:
    """The SPaT behind each decision is at least the injected 0.150 s old and not stale."""
    metrics = suite[("single-red", "proposed")].metrics
    assert metrics is not None
    assert 150.0 <= metrics["spat_age_ms_p50"] <= 400.0


def test_flow_bsms_come_from_the_connected_vehicles_only(
    suite: Suite,
) -> None:
    """flow-red, half its flows connected by the seed's draw: the truth flags exactly the drawn
    vehicles, and every connected-vehicle BSM the OBU handed the warner carries the TemporaryID
    of a vehicle the truth flags connected, never of one it does not."""
    outcome = suite[(RECORDED, "proposed")]
    assert outcome.ok, outcome.error
    scenario = load_scenario(RECORDED)
    drawn = flow_vehicles(scenario.flows, scenario.seed, scenario.duration_s)
    connected_in_truth: set[str] = set()
    unconnected_in_truth: set[str] = set()
    bsm_ids: set[bytes] = set()
    with (outcome.spec.out_dir / "recording.mcap").open("rb") as stream:
        reader = make_reader(stream)
        topics = ["/raw/rig/truth/vehicles", "/raw/obu-sim/obu/v2x"]
        for _, channel, msg in reader.iter_messages(topics=topics):
            payload = base64.b64decode(json.loads(msg.data)["data"])
            if channel.topic.endswith("truth/vehicles"):
                for v in json.loads(payload)["vehicles"]:
                    if v["id"] != "ego":
                        (connected_in_truth if v["connected"] else unconnected_in_truth).add(
                            v["id"]
                        )
            elif isinstance(frame := decode_frame(payload), Bsm):
                bsm_ids.add(frame.core.temp_id)
    assert connected_in_truth == {v.id for v in drawn if v.connected} & (
        connected_in_truth | unconnected_in_truth
    )
    assert unconnected_in_truth and connected_in_truth  # both kinds drove in the run
    assert bsm_ids and bsm_ids <= {temp_id(vid) for vid in connected_in_truth}
    assert not bsm_ids & {temp_id(vid) for vid in unconnected_in_truth}


def test_a_run_returns_with_raw_frames_and_its_views_come_on_first_use(tmp_path: Path) -> None:
    """Without `decode` the run returns with its recording as the recorder wrote it (whole,
    raw channels only: no decoding on the run's time); the decoded channels and the fixes are
    added on first use."""
    scenario = load_scenario("single-red").model_copy(update={"duration_s": 8.0})
    res = warm_run_fn()(
        scenario,
        warner="rlrws",
        driver=None,
        mode="lockstep",
        seed=None,
        out_dir=tmp_path,
        figure=False,
        unaided=False,
    )
    assert res.ok, res.error
    recording = tmp_path / "recording.mcap"
    assert is_whole(recording) and not is_decoded(recording)
    with recording.open("rb") as stream:
        topics = {c.topic for c in make_reader(stream).get_summary().channels.values()}
    assert "/raw/rig/truth/signal" in topics and all(t.startswith("/raw/") for t in topics)
    assert ensure_decoded(recording) and is_decoded(recording)
    with recording.open("rb") as stream:
        decoded = {c.topic for c in make_reader(stream).get_summary().channels.values()}
    assert topics < decoded and {"/rig/truth/signal", "/fix/ego"} <= decoded


def test_the_recording_opens_in_foxglove(tmp_path: Path) -> None:
    """recording.mcap of a run asked to decode it (`rlrws-hil run --decode`): registered
    encodings, every message valid against its channel's schema, LocationFix of the ego and of
    the connected platoon, UTC times from utc_t0, and the run's time mode."""
    base = load_scenario("platoon-green-to-red")
    platoon = [v.model_copy(update={"connected": True}) for v in base.vehicles]
    scenario = base.model_copy(update={"vehicles": platoon, "duration_s": 20.0})
    res = warm_run_fn()(
        scenario,
        warner="rlrws",
        driver=None,
        mode="lockstep",
        seed=None,
        out_dir=tmp_path,
        decode=True,
    )
    assert res.ok, res.error
    t0_ns = mcap_format.epoch_ns(scenario.utc_t0)
    validators: dict[int, jsonschema.Draft202012Validator] = {}
    schemas: dict[str, Any] = {}  # by topic
    fixes: set[str] = set()
    with (tmp_path / "recording.mcap").open("rb") as stream:
        reader = make_reader(stream)
        (meta,) = [m.metadata for m in reader.iter_metadata() if m.name == "rlrws"]
        for schema, channel, msg in reader.iter_messages(log_time_order=False):
            assert msg.log_time >= t0_ns
            if schema.name == "foxglove.LocationFix":  # the SDK's own type, in protobuf
                assert protobuf_message(schema.name, schema.data, msg.data).frame_id
                fixes.add(channel.topic)
                continue
            assert (channel.message_encoding, schema.encoding) == ("json", "jsonschema")
            body = json.loads(msg.data)
            if schema.id not in validators:
                validators[schema.id] = jsonschema.Draft202012Validator(json.loads(schema.data))
            schemas[channel.topic] = validators[schema.id].schema
            validators[schema.id].validate(body)
    assert meta["time_mode"] == "lockstep" and meta["decoded"] == "true"
    assert "/fix/ego" in fixes and len(fixes) == 1 + len(platoon)
    layout = json.loads((Path(__file__).parents[3] / "docs" / "foxglove-layout.json").read_text())
    panels = layout["configById"]
    assert panels["map!rlrws"]["followTopic"] in fixes
    paths = [p["value"] for c in panels.values() for p in c.get("paths", [])]
    for path in paths:  # every field the layout shows is declared in its channel's schema
        topic, *fields = path.split(".")
        assert schema_at(schemas[topic], fields)["type"] in ("number", "integer", "string"), path


def test_lockstep_is_deterministic_with_and_without_the_dut_s_own_core(tmp_path: Path) -> None:
    """Also: the rig's CPUs are its own again after a run that gave the warner a core and
    then kept every process on it."""
    scenario = load_scenario("platoon-green-to-red")
    rig_cpus = affinity_of(os.getpid())
    outs = []
    for i, dut_core in enumerate((True, False)):
        res = run_scenario(
            scenario,
            warner="rlrws",
            driver=None,
            mode="lockstep",
            seed=None,
            out_dir=tmp_path / str(i),
            dut_core=dut_core,
        )
        assert res.ok, res.error
        outs.append(tmp_path / str(i))
        assert set(affinity_of(os.getpid()).values()) <= set(rig_cpus.values())
    for name in ("trajectory.csv", "metrics.json", "warnings.csv"):
        assert (outs[0] / name).read_bytes() == (outs[1] / name).read_bytes(), name
    placed = json.loads((outs[0] / "timing.json").read_text())["cpu_placement"]
    shared = json.loads((outs[1] / "timing.json").read_text())["cpu_placement"]
    cpus = sorted(os.sched_getaffinity(0))
    assert shared == {
        "dut_cpus": None, "dut_ready_after_s": None, "batch": SCHED_BATCH, "run_cpus": cpus,
        "warm_start": False,
    }  # fmt: skip
    assert placed["batch"] is SCHED_BATCH  # lockstep: throughput, not latency
    if len(cpus) > 1:  # the warner said it was ready, and everyone went to its CPU then
        assert len(placed["dut_cpus"]) == 1 and set(placed["dut_cpus"]) <= set(cpus)
        assert placed["run_cpus"] == placed["dut_cpus"]
        assert placed["dut_ready_after_s"] > 0


def test_a_copied_run_folder_replays_the_run_in_plain_sumo(tmp_path: Path) -> None:
    """The ego, warned, stops at the red behind its lead: signal, ego and lead per step of
    `trajectory.csv` come back from the folder's scenario.sumocfg, copied elsewhere."""
    run_dir = tmp_path / "run"
    run_ok("platoon-green-to-red", run_dir)
    copy = tmp_path / "copied" / "run"
    shutil.copytree(run_dir, copy)
    shutil.rmtree(run_dir)
    result = compare(copy)
    rows = read_trajectory(copy / "trajectory.csv")
    assert result.steps == len(rows) and not result.missing
    assert result.signal_mismatches == ()
    assert result.max_x_error_m < 0.02
    assert result.lead_mismatches == () and result.max_lead_x_error_m < 0.02
    assert {row.signal for row in rows} >= {"G", "Y", "R"}


def _kill_when_running(script: str, trajectory: Path) -> threading.Thread:
    """SIGKILL the run's process started as `script` (a descendant of this process: the rig's
    child, or a warm run's) once the closed loop has written steps."""
    me = psutil.Process()

    def kill() -> None:
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:
            running = trajectory.exists() and trajectory.stat().st_size > 2000
            for child in me.children(recursive=True):
                try:
                    if running and any(script in part for part in child.cmdline()):
                        child.kill()
                        return
                except psutil.Error:
                    continue
            time.sleep(0.1)

    killer = threading.Thread(target=kill, daemon=True)
    killer.start()
    return killer


def _assert_ended_in_error(out: Path, name: str) -> None:
    """The folder of a run one of whose processes died: it says so and keeps what it had."""
    assert not (out / "metrics.json").exists()
    assert not (out / "figure.png").exists()
    assert not (out / "trajectory.csv").exists() and (out / "trajectory.partial.csv").exists()
    body = json.loads((out / "run.json").read_text())
    assert body["status"] == "error" and name in body["reason"]
    assert "trajectory.partial.csv" in {f["name"] for f in body["files"]}
    with (out / "recording.mcap").open("rb") as stream:  # what there was of the run
        reader = make_reader(stream)
        topics = {c.topic for _s, c, _m in reader.iter_messages()}
        assert reader.get_summary() is not None  # complete and indexed
    assert {"/raw/rig/truth/signal", "/rig/truth/signal", "/fix/ego"} <= topics


@pytest.mark.parametrize(
    ("script", "name"),
    [("rlrws-warner", "rlrws-warner"), ("rlrws-record", "recorder"), ("rlrws.bus.hub", "hub")],
)
def test_a_killed_process_fails_the_run_with_its_name(
    tmp_path: Path, script: str, name: str
) -> None:
    """SIGKILL of the warner, of the recorder (a torn recording) or of the hub (every node
    loses the bus): the run fails at once naming it, and its folder says so, with a recording
    make_reader reads."""
    scenario = load_scenario("single-red")
    (tmp_path / "metrics.json").write_text("{}")  # an earlier run's: a failed run has none
    killer = _kill_when_running(script, tmp_path / "trajectory.partial.csv")
    start = time.monotonic()
    res = warm_run_fn()(  # its processes forks, found by their command lines (setproctitle)
        scenario, warner="rlrws", driver=None, mode="lockstep", seed=None, out_dir=tmp_path
    )
    killer.join(5)
    assert not res.ok
    assert res.error is not None and name in res.error
    assert time.monotonic() - start < 60  # it failed, it did not hang
    _assert_ended_in_error(tmp_path, name)


def test_realtime_run_completes_and_reports_pacing(tmp_path: Path) -> None:
    scenario = load_scenario("single-red").model_copy(update={"duration_s": 15.0})
    res = warm_run_fn()(
        scenario, warner="rlrws", driver=None, mode="realtime", seed=None, out_dir=tmp_path
    )
    assert res.ok, res.error
    assert (tmp_path / "pacing.json").exists()
    assert res.metrics["mode"] == "realtime"
    assert res.metrics["warning_count"] >= 10  # one warning a second reached the rig
    assert len(res.pacing_error_ms) == 150
    placement = json.loads((tmp_path / "timing.json").read_text())["cpu_placement"]
    assert placement["batch"] is False  # realtime keeps the latencies it measures
