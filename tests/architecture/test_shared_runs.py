"""The session's shared runs (`support.shared_runs`): one maker per key across processes, a
failure kept for every later asker, and one key for the same run however it is spelled."""

from __future__ import annotations

import multiprocessing
import os
import time
from pathlib import Path

import pytest
from support.shared_runs import SharedRuns, run_key

from hil.scenarios import load_scenario


def _ask(root: Path, name: str) -> None:
    """A worker's test: ask for key `k`, write what it got into `name`."""

    def make(folder: Path) -> int:
        with (root / "made").open("a") as f:
            f.write(f"{os.getpid()}\n")
        time.sleep(0.3)  # the other asker comes while this one makes it
        (folder / "file").write_text("x")
        return os.getpid()

    (root / name).write_text(str(SharedRuns(root / "store").get("k", make)))


def test_of_two_processes_asking_at_once_one_makes_the_value_and_both_read_it(
    tmp_path: Path,
) -> None:
    fork = multiprocessing.get_context("fork")
    procs = [fork.Process(target=_ask, args=(tmp_path, f"got-{i}")) for i in range(2)]
    for p in procs:
        p.start()
    for p in procs:
        p.join(30)
        assert p.exitcode == 0
    (maker,) = (tmp_path / "made").read_text().split()
    assert {(tmp_path / f"got-{i}").read_text() for i in range(2)} == {maker}
    assert (tmp_path / "store" / "k" / "file").read_text() == "x"


def test_a_failed_make_fails_every_later_asker_without_making_it_again(tmp_path: Path) -> None:
    store = SharedRuns(tmp_path)
    calls: list[Path] = []

    def make(folder: Path) -> int:
        calls.append(folder)
        raise ValueError("the rig said no")

    with pytest.raises(ValueError, match="the rig said no"):
        store.get("k", make)
    with pytest.raises(pytest.fail.Exception, match="k failed: ValueError"):
        store.get("k", make)
    assert calls == [tmp_path / "k"]


def test_a_run_has_one_key_however_it_is_spelled() -> None:
    sc = load_scenario("single-red")
    plain = run_key(sc, None, {})
    assert run_key(sc, sc.warner, {"dut_core": True, "shadows": ()}) == plain
    assert run_key(sc, "baseline", {}) != plain
    assert run_key(sc, None, {"record": False}) != plain
    assert run_key(sc.model_copy(update={"duration_s": 6.0}), None, {}) != plain
