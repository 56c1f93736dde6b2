"""Where a run's processes run: the device under test has a CPU core to itself until it is
ready, and a lockstep run then keeps to that one core.

A run starts five processes at once. The warner's start-up (its imports and the MPC's
solvers: about 1.4 s of CPU) is one thread's work under one GIL, and a lockstep rig waits for
it at the first warning that needs the core. Shared fairly with the four others on two cores,
it takes 1.6-1.9 s of wall, while the rig and the simulators reach that warning at 1.2-1.5 s
and then idle. On a HIL bench the device under test is an ECU of its own; here it
gets one CPU of the rig's set to itself and everything else (the rig, the simulators, the
recorder) shares the rest, until the warner says it is ready (`"ready": true` in its
heartbeat, `Node.set_ready`). Then a realtime run's processes get the whole set back.

A lockstep run's go to the warner's CPU instead (`gather`), all of them, the rig included.
Lockstep passes each step along a chain of processes (the rig's truth, the OBU, the warner,
back to the rig) that mostly wait for one another, so a second core buys little wall time,
and spread over two cores many hand-overs wake the other core, idle most of the time, which
costs more than the hand-over itself. Kept on one core, a warm single-red run alone costs
about a quarter less CPU, and a cold one takes no longer; two runs side by side keep both
cores busy and pay no such wake-ups, so a campaign's rate is the same either way
(docs/performance.md). The warner's CPU is leased (`lease_cpu`): runs side by side on
one machine take different CPUs while there are free ones (a campaign's workers, test
workers, rigs started by hand).

In lockstep the children also run under `SCHED_BATCH` (`set_batch`): nobody's latency
matters there, only the run's throughput, and a batch task does not preempt the one that woke
it: under the normal policy a message preempts its sender mid-step to wake the receiver.
Single-red takes 3.40 s with it against 3.62 s without (docs/performance.md).
Realtime runs keep the normal policy: their wake-up latencies are what they measure.

Placement and policy change when things run, never what they compute: lockstep results stay
byte-identical, realtime runs start before t = 0. Linux only (`sched_setaffinity`,
`sched_setscheduler`, `flock`); with fewer than two CPUs, or elsewhere, `DutCore` places
nothing.
"""

from __future__ import annotations

import contextlib
import fcntl
import os
import tempfile
import threading
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from rlrws.messages.heartbeat import Heartbeat


def _each_thread(pid: int, call: Callable[[int], object]) -> None:
    """`call(tid)` for every thread of process `pid` (listed in /proc/PID/task; the pid alone
    if that cannot be read). Placement is a matter of speed, never a reason to fail a run: a
    thread or process gone meanwhile is skipped, and a setting the system refuses (a CPU
    taken away from the rig's cpuset since) leaves that thread as it was."""
    try:
        tids = [int(t) for t in os.listdir(f"/proc/{pid}/task")]
    except OSError:
        tids = [pid]
    for tid in tids:
        with contextlib.suppress(OSError):
            call(tid)


def set_affinity(pid: int, cpus: Iterable[int]) -> None:
    """Allow every thread of process `pid` (threads started later inherit it) only `cpus`;
    `sched_setaffinity` of a pid alone would move that one thread."""
    mask = set(cpus)
    _each_thread(pid, lambda tid: os.sched_setaffinity(tid, mask))


def set_batch(pid: int) -> bool:
    """Put every thread of `pid` (threads started later inherit it) under SCHED_BATCH; False
    where there is no such policy."""
    policy = getattr(os, "SCHED_BATCH", None)
    if policy is None:
        return False
    _each_thread(pid, lambda tid: os.sched_setscheduler(tid, policy, os.sched_param(0)))
    return True


def affinity_of(pid: int) -> dict[int, frozenset[int]]:
    """The CPUs each thread of `pid` may run on, by thread id (for tests and diagnostics)."""
    out: dict[int, frozenset[int]] = {}
    for name in os.listdir(f"/proc/{pid}/task"):
        with contextlib.suppress(ProcessLookupError):
            out[int(name)] = frozenset(os.sched_getaffinity(int(name)))
    return out


_HAS_AFFINITY = hasattr(os, "sched_getaffinity")
LEASES_DIR = Path(tempfile.gettempdir()) / "rlrws-cpu-leases"
"""One lock file per CPU number, shared by every user's runs on the machine."""


class CpuLease:
    """CPU `cpu` for this process and its forks: held while its lock file is locked (`flock`,
    released by `close` or when the last process holding it exits, however it ends); `held`
    is False for a CPU taken while every one was leased, which is then shared."""

    def __init__(self, cpu: int, fd: int | None) -> None:
        self.cpu = cpu
        self._fd = fd

    @property
    def held(self) -> bool:
        return self._fd is not None

    def close(self) -> None:
        if self._fd is not None:
            os.close(self._fd)
            self._fd = None


def lease_cpu(cpus: Iterable[int], start: int, leases_dir: Path | None = None) -> CpuLease:
    """The first of `cpus` (ascending, from index `start` modulo their count, wrapping round)
    that nobody holds a lease on (in `leases_dir`, default `LEASES_DIR`); if every one is
    held, or leases cannot be taken here (no lock file can be made), the one at `start`, not
    held."""
    ordered = sorted(set(cpus))
    if not ordered:
        raise ValueError("no CPU to lease")
    leases_dir = leases_dir or LEASES_DIR
    try:
        leases_dir.mkdir(exist_ok=True)
        with contextlib.suppress(PermissionError):  # another user's: it is 1777 already
            leases_dir.chmod(0o1777)
    except OSError:
        return CpuLease(ordered[start % len(ordered)], None)
    for k in range(len(ordered)):
        cpu = ordered[(start + k) % len(ordered)]
        try:  # read-only: a lock file another user made is theirs, and locks all the same
            fd = os.open(leases_dir / f"cpu{cpu}.lock", os.O_RDONLY | os.O_CREAT, 0o444)
        except OSError:
            continue
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            os.close(fd)
            continue
        return CpuLease(cpu, fd)
    return CpuLease(ordered[start % len(ordered)], None)


@dataclass(frozen=True)
class CpuSplit:
    """The device under test's CPUs, everyone else's, and the whole set to return to;
    `lease`, the device under test's CPU's (`machine_split`)."""

    dut: frozenset[int]
    rest: frozenset[int]
    full: frozenset[int]
    lease: CpuLease | None = field(default=None, compare=False, repr=False)


def split_cpus(available: Iterable[int], pick: int = 0) -> CpuSplit | None:
    """CPU number `pick` (modulo their count, in ascending order) for the device under test,
    the others for the rest; None below two CPUs."""
    cpus = sorted(set(available))
    if len(cpus) < 2:
        return None
    dut = cpus[pick % len(cpus)]
    return CpuSplit(frozenset({dut}), frozenset(cpus) - {dut}, frozenset(cpus))


def machine_split() -> CpuSplit | None:
    """`split_cpus` of the CPUs this process may use, the device under test's leased
    (`lease_cpu`, tried from the one this process's id picks): rigs side by side start their
    warners, and keep their lockstep runs, on different CPUs while there are free ones. None
    where affinity cannot be set, or with one CPU."""
    if not hasattr(os, "sched_setaffinity") or not Path("/proc/self/task").is_dir():
        return None
    cpus = sorted(os.sched_getaffinity(0))
    if len(cpus) < 2:
        return None
    lease = lease_cpu(cpus, start=os.getpid())
    split = split_cpus(cpus, pick=cpus.index(lease.cpu))
    return replace(split, lease=lease) if split is not None else None


class DutCore:
    """One run's placement: `isolate` the rig, `place` each child as it starts (with `batch`,
    under SCHED_BATCH too), and `release` everyone when the device under test reports ready
    (`on_status`, a `Node.watch_status` callback) or when the run ends, whichever comes
    first: onto the whole set, or with `gather` (lockstep) onto the device under test's CPU,
    where a child started later goes too. `close` at the run's end gives the lease back.
    Thread-safe; idempotent."""

    def __init__(
        self, dut_name: str, split: CpuSplit | None, batch: bool = False, gather: bool = False
    ) -> None:
        self.dut_name = dut_name
        self.split = split
        self.batch = batch
        self.gather = gather
        self._lock = threading.Lock()
        self._pids: list[int] = []
        self._released = split is None
        self._closed = False
        self._started = time.monotonic()
        self.ready_after_s: float | None = None
        """Wall seconds from `isolate` to the device under test's ready heartbeat."""

    def isolate(self) -> None:
        """Confine the rig's own threads to the shared CPUs (from now until `release`)."""
        self._started = time.monotonic()
        with self._lock:
            if not self._released and self.split is not None:
                set_affinity(os.getpid(), self.split.rest)

    def place(self, name: str, pid: int) -> None:
        """Confine a child just started: the device under test alone, the others shared.
        Called right after the spawn, before the child's interpreter starts any thread."""
        if self.batch:
            self.batch = set_batch(pid)
        with self._lock:
            if self.split is None:
                return
            if self._released:  # started after the release: where the others went
                if self.gather:
                    set_affinity(pid, self.split.dut)
                return
            self._pids.append(pid)
            set_affinity(pid, self.split.dut if name == self.dut_name else self.split.rest)

    def on_status(self, heartbeat: Heartbeat) -> None:
        """A heartbeat: the device under test's says whether it is ready (one without a
        `ready` field, from a warner that does not say, counts as ready)."""
        if heartbeat.name == self.dut_name and heartbeat.ready:
            if self.ready_after_s is None:
                self.ready_after_s = round(time.monotonic() - self._started, 3)
            self.release()

    def release(self) -> None:
        """Every process placed, and the rig, back on the whole set (with `gather`: on the
        device under test's CPU)."""
        with self._lock:
            if self._released or self.split is None:
                return
            self._released = True
            cpus = self.split.dut if self.gather else self.split.full
            for pid in [*self._pids, os.getpid()]:
                set_affinity(pid, cpus)

    def close(self) -> None:
        """The run is over (its processes stopped): `release`, the rig back on the whole set
        (a process that goes on to other work, or another run, has every CPU again), and the
        device under test's CPU's lease given back."""
        self.release()
        with self._lock:
            if self.split is None or self._closed:
                return
            self._closed = True
            if self.gather:
                set_affinity(os.getpid(), self.split.full)
            if self.split.lease is not None:
                self.split.lease.close()

    def summary(self) -> dict[str, Any]:
        """What `timing.json` says of the placement: the device under test's CPU while it
        started, when it was ready, the policy, and the CPUs the run's processes had after
        that (`run_cpus`: those of the rig where nothing was placed)."""
        if self.split is None:
            return {
                "dut_cpus": None,
                "dut_ready_after_s": None,
                "batch": self.batch,
                "run_cpus": sorted(os.sched_getaffinity(0)) if _HAS_AFFINITY else None,
            }
        return {
            "dut_cpus": sorted(self.split.dut),
            "dut_ready_after_s": self.ready_after_s,
            "batch": self.batch,
            "run_cpus": sorted(self.split.dut if self.gather else self.split.full),
        }
