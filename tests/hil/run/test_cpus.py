"""CPU placement of a run's processes (`hil.run.cpus`), on real child processes."""

from __future__ import annotations

import contextlib
import os
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

from hil.run.cpus import (
    CpuSplit,
    DutCore,
    affinity_of,
    lease_cpu,
    machine_split,
    set_affinity,
    set_batch,
    split_cpus,
)
from rlrws.messages.heartbeat import Heartbeat

pytestmark = pytest.mark.processes

CPUS = frozenset(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else frozenset()
several_cpus = pytest.mark.skipif(len(CPUS) < 2, reason="placement needs two CPUs or more")


def test_the_dut_s_cpu_is_picked_in_order_and_one_cpu_is_no_split() -> None:
    three = CpuSplit(frozenset({1}), frozenset({2, 3}), frozenset({1, 2, 3}))
    assert split_cpus([3, 1, 2]) == three
    assert split_cpus([3, 1, 2], pick=2) == CpuSplit(
        frozenset({3}), frozenset({1, 2}), frozenset({1, 2, 3})
    )
    assert split_cpus([0, 1], pick=7) == CpuSplit(frozenset({1}), frozenset({0}), frozenset({0, 1}))
    assert split_cpus([5]) is None
    assert split_cpus([]) is None


def test_leases_spread_over_the_cpus_then_share_the_one_picked(tmp_path: Path) -> None:
    first = lease_cpu([7, 3, 5], start=4, leases_dir=tmp_path)  # [3, 5, 7][4 % 3]: CPU 5
    second = lease_cpu([3, 5, 7], start=4, leases_dir=tmp_path)
    third = lease_cpu([3, 5, 7], start=4, leases_dir=tmp_path)
    assert (first.cpu, second.cpu, third.cpu) == (5, 7, 3)
    assert first.held and second.held and third.held
    fourth = lease_cpu([3, 5, 7], start=4, leases_dir=tmp_path)  # every one held: shared
    assert fourth.cpu == 5 and not fourth.held
    second.close()
    again = lease_cpu([3, 5, 7], start=4, leases_dir=tmp_path)
    assert again.cpu == 7 and again.held
    for lease in (first, third, fourth, again):
        lease.close()
    with pytest.raises(ValueError, match="no CPU"):
        lease_cpu([], start=0, leases_dir=tmp_path)


def test_a_lease_ends_with_the_process_that_held_it(tmp_path: Path) -> None:
    code = (
        "import sys; from pathlib import Path; from hil.run.cpus import lease_cpu\n"
        f"lease = lease_cpu([0, 1], start=0, leases_dir=Path({str(tmp_path)!r}))\n"
        "print(lease.cpu, lease.held, flush=True); sys.stdin.readline()\n"
    )
    proc = subprocess.Popen(
        [sys.executable, "-c", code], stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True
    )
    assert proc.stdout is not None and proc.stdout.readline().split() == ["0", "True"]
    held = lease_cpu([0, 1], start=0, leases_dir=tmp_path)
    assert held.cpu == 1  # the child's is taken
    held.close()
    proc.kill()  # no close: the kernel drops the lock with the process
    proc.wait()
    after = lease_cpu([0, 1], start=0, leases_dir=tmp_path)
    assert after.cpu == 0 and after.held
    after.close()


def test_rigs_side_by_side_lease_the_warner_s_cpu() -> None:
    split = machine_split()
    if len(CPUS) < 2:
        assert split is None
        return
    assert split is not None and split.lease is not None
    try:
        assert split.dut == {split.lease.cpu} and split.full == CPUS
        assert split.rest == CPUS - split.dut
    finally:
        split.lease.close()


def test_without_a_split_nothing_is_touched() -> None:
    before = affinity_of(os.getpid())
    core = DutCore("rlrws-warner", None)
    core.isolate()
    core.place("rlrws-warner", os.getpid())
    core.on_status(Heartbeat(name="rlrws-warner", state="ok", ready=True))
    core.close()
    assert affinity_of(os.getpid()) == before
    assert core.summary() == {
        "dut_cpus": None,
        "dut_ready_after_s": None,
        "batch": False,
        "run_cpus": sorted(os.sched_getaffinity(0)),
    }


@pytest.fixture
def children() -> Iterator[dict[str, subprocess.Popen[bytes]]]:
    """Two idle Python children with a second thread each, and the test process restored."""
    code = "import threading, time; threading.Thread(target=time.sleep, args=(30,)).start()"
    procs = {name: subprocess.Popen([sys.executable, "-c", code]) for name in ("dut", "sim")}
    mine = affinity_of(os.getpid())
    try:
        yield procs
    finally:
        for proc in procs.values():
            proc.kill()
            proc.wait()
        for tid, cpus in mine.items():
            with contextlib.suppress(ProcessLookupError):
                os.sched_setaffinity(tid, cpus)


def _cpus_of(pid: int) -> set[frozenset[int]]:
    return set(affinity_of(pid).values())


def _placed(
    procs: dict[str, subprocess.Popen[bytes]], *names: str, gather: bool = False
) -> tuple[DutCore, CpuSplit]:
    """A placement on this machine's CPUs with the rig isolated and `names` placed."""
    split = machine_split()
    assert split is not None
    core = DutCore("dut", split, gather=gather)
    core.isolate()
    for name in names:
        core.place(name, procs[name].pid)
    return core, split


@several_cpus
def test_the_dut_runs_alone_until_it_says_ready_then_everyone_has_every_cpu(
    children: dict[str, subprocess.Popen[bytes]],
) -> None:
    core, split = _placed(children, "dut", "sim")
    assert split.full == CPUS
    assert _cpus_of(children["dut"].pid) == {split.dut}
    assert _cpus_of(children["sim"].pid) == {split.rest}
    assert _cpus_of(os.getpid()) == {split.rest}  # every thread of the rig, not one

    core.on_status(Heartbeat(name="sim", state="ok", ready=True))  # not the DUT
    core.on_status(Heartbeat(name="dut", state="ok", ready=False))  # still starting
    assert _cpus_of(children["dut"].pid) == {split.dut}
    assert core.ready_after_s is None

    core.on_status(Heartbeat(name="dut", state="ok", ready=True))
    for pid in (children["dut"].pid, children["sim"].pid, os.getpid()):
        assert _cpus_of(pid) == {split.full}
    assert core.ready_after_s is not None and core.ready_after_s >= 0
    summary = core.summary()
    assert summary["dut_cpus"] == sorted(split.dut)

    core.place("sim", children["sim"].pid)  # a child started after the release: left alone
    assert _cpus_of(children["sim"].pid) == {split.full}
    assert summary["run_cpus"] == sorted(split.full)
    core.close()
    assert split.lease is not None and not split.lease.held


@several_cpus
def test_a_lockstep_run_gathers_on_the_dut_s_cpu_once_it_is_ready(
    children: dict[str, subprocess.Popen[bytes]],
) -> None:
    core, split = _placed(children, "dut", gather=True)
    assert _cpus_of(children["dut"].pid) == {split.dut}
    assert _cpus_of(os.getpid()) == {split.rest}
    core.on_status(Heartbeat(name="dut", state="ok", ready=True))
    for pid in (children["dut"].pid, os.getpid()):
        assert _cpus_of(pid) == {split.dut}
    core.place("sim", children["sim"].pid)  # started after the release: with the others
    assert _cpus_of(children["sim"].pid) == {split.dut}
    assert core.summary()["run_cpus"] == sorted(split.dut)
    core.close()  # the run is over: the rig, a process that goes on, has every CPU again
    core.close()
    assert _cpus_of(os.getpid()) == {split.full}
    assert split.lease is not None and not split.lease.held


@several_cpus
def test_a_release_without_ready_restores_every_cpu(
    children: dict[str, subprocess.Popen[bytes]],
) -> None:
    core, split = _placed(children, "dut")
    children["sim"].kill()
    children["sim"].wait()
    core.place("sim", children["sim"].pid)  # gone already: skipped
    core.release()
    core.release()
    assert _cpus_of(children["dut"].pid) == {split.full}
    assert _cpus_of(os.getpid()) == {split.full}
    assert core.summary()["dut_ready_after_s"] is None
    core.close()


@several_cpus
def test_a_mask_the_system_refuses_leaves_the_threads_where_they_were(
    children: dict[str, subprocess.Popen[bytes]],
) -> None:
    pid = children["sim"].pid
    before = _cpus_of(pid)
    set_affinity(pid, {max(CPUS) + 4096})  # no such CPU: EINVAL, not an exception here
    assert _cpus_of(pid) == before
    set_affinity(2**22 + 12345, CPUS)  # no such process
    assert set_batch(2**22 + 12345) is hasattr(os, "SCHED_BATCH")  # skipped as well


@several_cpus
def test_a_warner_whose_heartbeat_does_not_say_is_ready_at_its_first(
    children: dict[str, subprocess.Popen[bytes]],
) -> None:
    core, split = _placed(children, "dut")
    assert _cpus_of(children["dut"].pid) == {split.dut}
    core.on_status(Heartbeat.from_json(b'{"name": "dut", "state": "ok"}'))
    assert _cpus_of(children["dut"].pid) == {split.full}
    assert core.ready_after_s is not None
    core.close()


@pytest.mark.skipif(not hasattr(os, "SCHED_BATCH"), reason="no SCHED_BATCH here")
def test_batch_covers_every_thread_and_the_threads_started_after() -> None:
    code = (
        "import os, sys, threading, time\n"
        "threading.Thread(target=time.sleep, args=(30,), daemon=True).start()\n"
        "sys.stdin.readline()\n"  # the parent has set the policy: start one more thread
        "threading.Thread(target=time.sleep, args=(30,), daemon=True).start()\n"
        "print(sorted({os.sched_getscheduler(int(t)) for t in os.listdir('/proc/self/task')}),"
        " flush=True)\n"
        "sys.stdin.readline()\n"
    )
    proc = subprocess.Popen(
        [sys.executable, "-c", code], stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True
    )
    try:
        assert proc.stdin is not None and proc.stdout is not None
        deadline = time.monotonic() + 10.0
        while len(os.listdir(f"/proc/{proc.pid}/task")) < 2:  # the first extra thread is up
            assert proc.poll() is None and time.monotonic() < deadline, "the child did not start"
            time.sleep(0.005)
        core = DutCore("dut", None, batch=True)
        core.place("sim", proc.pid)
        proc.stdin.write("\n")
        proc.stdin.flush()
        assert proc.stdout.readline().strip() == f"[{os.SCHED_BATCH}]"
        assert core.summary()["batch"] is True
    finally:
        proc.kill()
        proc.wait()
