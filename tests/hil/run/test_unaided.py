"""The unaided runs' cache (hil.run.unaided): its key, a hit, a miss, two writers at once.

The run function is a stand-in that writes a file and returns an outcome, so these tests
start no SUMO; `test_vs_unaided_runs.py` runs the real pair."""

from __future__ import annotations

import json
import multiprocessing
import time
from pathlib import Path

import pytest

from hil.judge.vs_unaided import Outcome
from hil.run.unaided import (
    OUTCOME_FILE,
    UnaidedCache,
    UnaidedError,
    code_version,
    unaided_key,
    unaided_scenario,
)
from hil.scenarios import load_scenario
from hil.scenarios.loader import with_fault
from hil.scenarios.model import DriverSpec, Scenario

OUTCOME = Outcome(False, False, 4.5, None, 7.6)


class CountingRun:
    """Counts its calls; each writes the trajectory a real run would and returns OUTCOME."""

    def __init__(self, pause_s: float = 0.0) -> None:
        self.calls: list[Scenario] = []
        self.pause_s = pause_s

    def __call__(self, scenario: Scenario, out_dir: Path) -> Outcome:
        self.calls.append(scenario)
        (out_dir / "trajectory.csv").write_text("t_s\n0.0\n", encoding="utf-8")
        time.sleep(self.pause_s)
        return OUTCOME


def test_the_unaided_scenario_has_no_warner_faults_or_link_and_the_unaided_driver() -> None:
    sc = with_fault(load_scenario("single-red"), {"kind": "rsu-outage", "start_s": 15.0}, "x")
    un = unaided_scenario(sc)
    assert un.warner == "none" and un.faults == [] and un.acceptance == []
    assert un.driver == sc.driver.unaided() != sc.driver  # compliant acts on the display
    assert (un.seed, un.ego, un.vehicles, un.signal) == (sc.seed, sc.ego, sc.vehicles, sc.signal)


def test_the_key_is_the_scenario_without_the_system_its_seed_driver_and_code() -> None:
    sc = load_scenario("single-red")
    key = unaided_key(unaided_scenario(sc), "src-a")
    faulted = with_fault(sc, {"kind": "gnss-outage", "start_s": 15.0}, "x")
    latency = sc.model_copy(update={"link": sc.link.model_copy(update={"latency_s": 0.5})})
    two_rsus = load_scenario("single-red-two-rsus")  # another name, one more RSU: same world
    for same in (faulted, latency, sc.model_copy(update={"warner": "baseline"}), two_rsus):
        assert unaided_key(unaided_scenario(same), "src-a") == key
    for other in (
        sc.model_copy(update={"seed": sc.seed + 1}),
        sc.model_copy(update={"driver": DriverSpec(name="red-runner")}),
        sc.model_copy(update={"duration_s": sc.duration_s + 1}),
    ):
        assert unaided_key(unaided_scenario(other), "src-a") != key
    assert unaided_key(unaided_scenario(sc), "src-b") != key


def test_a_hit_runs_nothing_and_a_changed_scenario_is_a_miss(tmp_path: Path) -> None:
    cache = UnaidedCache(tmp_path, code="src-test")
    run = CountingRun()
    sc = load_scenario("single-red")
    first = cache.get(sc, run)
    assert len(run.calls) == 1 and run.calls[0].warner == "none"
    assert first.outcome == OUTCOME and first.driver == sc.driver.unaided().name
    entry = tmp_path / first.key
    assert first.folder == entry and (entry / "trajectory.csv").is_file()
    assert json.loads((entry / OUTCOME_FILE).read_text()) == OUTCOME.to_json()
    again = cache.get(with_fault(sc, {"kind": "rsu-outage", "start_s": 15.0}, "x"), run)
    assert len(run.calls) == 1 and again == first  # a fault is the warner's: the same entry
    moved = cache.get(sc.model_copy(update={"seed": sc.seed + 1}), run)
    assert len(run.calls) == 2 and moved.key != first.key
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted([first.key, moved.key])


def test_a_run_that_fails_leaves_no_entry(tmp_path: Path) -> None:
    def failing(scenario: Scenario, out_dir: Path) -> Outcome:
        (out_dir / "trajectory.csv").write_text("half", encoding="utf-8")
        raise UnaidedError("SUMO died")

    with pytest.raises(UnaidedError, match="SUMO died"):
        UnaidedCache(tmp_path, code="src-test").get(load_scenario("single-red"), failing)
    assert list(tmp_path.iterdir()) == []


def test_an_unreadable_entry_is_an_error_naming_it(tmp_path: Path) -> None:
    cache = UnaidedCache(tmp_path, code="src-test")
    key = unaided_key(unaided_scenario(load_scenario("single-red")), "src-test")
    (tmp_path / key).mkdir()
    (tmp_path / key / OUTCOME_FILE).write_text("{not json", encoding="utf-8")
    with pytest.raises(UnaidedError, match=f"{key}.*unreadable"):
        cache.get(load_scenario("single-red"), CountingRun())


def _writer(root: str, barrier: multiprocessing.synchronize.Barrier) -> None:
    barrier.wait()  # both look the key up before either has stored it
    UnaidedCache(Path(root), code="src-test").get(load_scenario("single-red"), CountingRun(0.5))


def test_two_processes_storing_one_key_at_once_both_finish_with_one_entry(tmp_path: Path) -> None:
    ctx = multiprocessing.get_context("fork")
    barrier = ctx.Barrier(2)
    writers = [ctx.Process(target=_writer, args=(str(tmp_path), barrier)) for _ in range(2)]
    for p in writers:
        p.start()
    for p in writers:
        p.join(30)
    assert [p.exitcode for p in writers] == [0, 0]
    entries = list(tmp_path.iterdir())
    assert len(entries) == 1 and not entries[0].name.startswith(".")  # no temporary left
    assert json.loads((entries[0] / OUTCOME_FILE).read_text()) == OUTCOME.to_json()
    assert sorted(p.name for p in entries[0].iterdir()) == [OUTCOME_FILE, "trajectory.csv"]


def test_the_code_version_changes_with_any_source(tmp_path: Path) -> None:
    (tmp_path / "hil").mkdir()
    (tmp_path / "hil" / "a.py").write_text("x = 1\n")
    before = code_version(tmp_path)
    (tmp_path / "hil" / "a.py").write_text("x = 2\n")
    assert code_version(tmp_path) != before and before.startswith("src-")
    built = tmp_path / "hil" / "_build"
    built.mkdir()
    after = code_version(tmp_path)
    (built / "_kernels.py").write_text("x = 3\n")  # a build's copy of a source: no new version
    assert code_version(tmp_path) == after
