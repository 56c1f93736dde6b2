"""Running points on dask.distributed, storing each row as it arrives, with a progress bar.

By default the cluster is an embedded `LocalCluster`: worker processes with one thread each
(libsumo allows one simulation per process; a run keeps up to five processes busy), the
scheduler, the workers and the dashboard on 127.0.0.1. With `--scheduler ADDRESS` the client
joins a cluster started with `dask scheduler` and `dask worker`; the campaign folder must then
be a path every worker can write to (one machine, or a shared file system).

Each task (`run_task`) runs its point in a fresh fork of its worker thread's fork server
(`hil.campaign.forkserver`): the heavy imports are paid once per worker, the rig's and its
processes' (which start warm, `hil.run.zygote`). A fork that crashes
is retried once, then the point is an `error` row with the reason; so is a point whose worker
process died (the scheduler gives it to another worker once: `allowed-failures` is 1 on the
embedded cluster). Rows go to the store (`hil.campaign.store`) as they come.
"""

from __future__ import annotations

import contextlib
import logging
import os
import threading
import time
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from rich.console import Console
from rich.progress import (
    BarColumn,
    MofNCompleteColumn,
    Progress,
    TextColumn,
    TimeElapsedColumn,
    TimeRemainingColumn,
)

from hil.campaign import worker_setup
from hil.campaign.forkserver import ForkPool, ForkServer, ForkServerDied
from hil.campaign.model import CampaignError, Kept
from hil.campaign.points import Point
from hil.campaign.runner import base_row, run_dir_of
from hil.campaign.store import Store

RUN_FN = "hil.campaign.runner:run_point"
ATTEMPTS = 2
"""A point's tries when its run's process crashes: the first, and one retry."""
_servers = threading.local()


def _server(out_root: Path, pool: Path | None) -> ForkServer:
    """This worker thread's fork server, made on first use or again if it died: forked by the
    campaign's pool where there is one to reach, else started here."""
    server: ForkServer | None = getattr(_servers, "server", None)
    if server is None or not server.alive():
        name = f"{os.uname().nodename}-{os.getpid()}-{threading.get_ident()}"
        log, scratch = out_root / "workers" / f"{name}.log", out_root / "workers" / "tmp"
        server = _pool_server(log, scratch, pool) or ForkServer(log, scratch)
        _servers.server = server
    return server


def _pool_server(log: Path, scratch: Path, pool: Path | None) -> ForkServer | None:
    """A server forked by the campaign's pool; None without a pool, or if it is gone."""
    if pool is None:
        return None
    try:
        return ForkServer(log, scratch, pool=pool)
    except (OSError, ForkServerDied):
        return None


def run_task(
    point: Point,
    out_root: Path,
    code: str,
    kept: Kept,
    fn: str = RUN_FN,
    pool: Path | None = None,
) -> dict[str, Any]:
    """A dask task: the point's row, from a fresh fork; retried once if the fork crashed.
    `pool`: the socket of the campaign's `ForkPool` (None: each worker starts its own)."""
    reasons: list[str] = []
    for attempt in range(1, ATTEMPTS + 1):
        try:
            exit_code, row = _server(out_root, pool).call(fn, point, out_root, code, kept)
        except ForkServerDied as exc:
            reasons.append(str(exc))
            continue
        if row is not None:
            return {**row, "attempts": attempt, "worker": _worker_address()}
        how = f"killed by signal {-exit_code}" if exit_code < 0 else f"exit code {exit_code}"
        reasons.append(f"the run's process crashed ({how})")
    run_dir = run_dir_of(out_root, point).resolve()
    return {
        **base_row(point, run_dir, code),
        "status": "error",
        "error": "; then ".join(reasons),
        "attempts": ATTEMPTS,
        "worker": _worker_address(),
    }


def _worker_address() -> str | None:
    """The dask worker running this task (None outside one)."""
    from distributed import get_worker

    try:
        return str(get_worker().address)
    except ValueError:
        return None


SCHEDULER_TIMEOUT_S = 20.0
"""How long `--scheduler` is tried before the campaign is refused (dask retries a refused
connection until then)."""
WORKERS_TIMEOUT_S = 60.0
"""How long a given scheduler may go without a worker before the campaign is refused."""


@contextlib.contextmanager
def open_client(scheduler: str | None, workers: int, console: Console) -> Iterator[Any]:
    """A dask client: on the given scheduler, or on an embedded LocalCluster on loopback."""
    import dask
    from distributed import Client, LocalCluster

    if scheduler is not None:
        try:
            client = Client(scheduler, timeout=f"{SCHEDULER_TIMEOUT_S}s")
        except (OSError, ValueError, TypeError) as err:  # refused, timed out, no address
            raise CampaignError(f"--scheduler {scheduler}: {err}") from None
        with client:
            try:
                client.wait_for_workers(1, timeout=WORKERS_TIMEOUT_S)
            except TimeoutError:
                raise CampaignError(
                    f"--scheduler {scheduler}: no worker joined in {WORKERS_TIMEOUT_S:g} s"
                ) from None
            count = len(client.scheduler_info()["workers"])
            console.print(f"scheduler {scheduler}: {count} workers")
            yield client
        return
    with dask.config.set({"distributed.scheduler.allowed-failures": 1}):
        cluster = LocalCluster(
            n_workers=workers,
            threads_per_worker=1,
            processes=True,
            host="127.0.0.1",
            scheduler_port=0,
            dashboard_address="127.0.0.1:0",
            silence_logs=logging.ERROR,
            preload=[worker_setup.PRELOAD],  # Ctrl-C is the campaign's to answer
        )
    try:
        with Client(cluster) as client:
            link = cluster.dashboard_link if _has_dashboard(cluster) else None
            console.print(f"dashboard: {link}" if link else "dashboard: off (bokeh is missing)")
            yield client
    finally:
        cluster.close()


def _has_dashboard(cluster: Any) -> bool:
    return "dashboard" in (cluster.scheduler_info.get("services") or {})


class LazyClient:
    """The campaign's dask client, opened (`open_client`) when the first point is to run, and
    closed on exit: a resumed campaign whose points all finished before starts no cluster
    (nor imports dask) and only writes its report again. The embedded cluster's workers get
    their fork servers from a `ForkPool` started just before it (its log `pool_log`); the
    workers of a given scheduler, maybe on other machines, start their own."""

    def __init__(
        self, scheduler: str | None, workers: int, console: Console, pool_log: Path
    ) -> None:
        self._args = (scheduler, workers, console)
        self._pool_log: Path | None = pool_log if scheduler is None else None
        self._stack = contextlib.ExitStack()
        self._client: Any = None
        self.workers = 0
        """The cluster's workers when it was opened (0: never opened)."""
        self.pool: Path | None = None
        """The socket of the embedded cluster's fork pool (None: none)."""

    @property
    def opened(self) -> bool:
        return self._client is not None

    def get(self) -> Any:
        """The client, opening the cluster on first use (CampaignError if it cannot be)."""
        if self._client is None:
            if self._pool_log is not None:  # closed after the cluster, whose workers use it
                self.pool = self._stack.enter_context(ForkPool(self._pool_log)).path
            client = self._stack.enter_context(open_client(*self._args))
            self.workers = len(client.scheduler_info()["workers"])
            self._client = client
        return self._client

    def __enter__(self) -> LazyClient:
        return self

    def __exit__(self, *exc: object) -> None:
        self._stack.close()


@dataclass
class Tally:
    """Live counts for the progress bar."""

    passed: int = 0
    failed: int = 0
    error: int = 0
    ran: int = 0
    run_wall_s: list[float] = field(default_factory=list)
    arrivals_s: list[float] = field(default_factory=list)
    """When each row of this session arrived (monotonic seconds)."""
    first_wall_s: float = 0.0
    """The wall time of the first row's run."""

    def add(self, row: dict[str, Any]) -> None:
        status = str(row.get("status"))
        if status in ("passed", "failed", "error"):
            setattr(self, status, getattr(self, status) + 1)


class Engine:
    """Runs lists of points on a client, each point once per campaign, rows to the store."""

    def __init__(
        self,
        client: LazyClient,
        store: Store,
        out_root: Path,
        code: str,
        kept: Kept,
        console: Console,
        done: dict[str, dict[str, Any]] | None = None,
        fn: str = RUN_FN,
    ) -> None:
        self.client = client
        self.store = store
        self.out_root = out_root
        self.code = code
        self.kept = kept
        self.console = console
        self.fn = fn
        self.done: dict[str, dict[str, Any]] = dict(done or {})
        self.resumed = len(self.done)
        self.tally = Tally()
        for row in self.done.values():
            self.tally.add(row)
        self._progress = Progress(
            TextColumn("{task.description}"),
            BarColumn(),
            MofNCompleteColumn(),
            TextColumn(
                "[green]{task.fields[passed]} passed [red]{task.fields[failed]} failed "
                "[yellow]{task.fields[error]} error"
            ),
            TimeElapsedColumn(),
            TextColumn("ETA"),
            TimeRemainingColumn(),
            console=console,
        )
        self._task = self._progress.add_task(
            "campaign", total=len(self.done), completed=len(self.done), **self._fields()
        )

    def _fields(self) -> dict[str, int]:
        return {"passed": self.tally.passed, "failed": self.tally.failed, "error": self.tally.error}

    def __enter__(self) -> Engine:
        self._progress.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._progress.stop()

    def run(
        self, points: Sequence[Point], description: str = "campaign"
    ) -> dict[str, dict[str, Any]]:
        """Run the points not done yet; every point's row by id. On KeyboardInterrupt the
        points in flight are cancelled and what finished stays stored. The cluster opens
        when a point is to run, not before."""
        todo = {p.point_id: p for p in points if p.point_id not in self.done}
        self._progress.update(self._task, description=description)
        if not todo:
            return {p.point_id: self.done[p.point_id] for p in points}
        from distributed import as_completed

        client = self.client.get()
        self._progress.update(self._task, total=self._progress.tasks[0].total + len(todo))
        futures = {
            client.submit(
                run_task,
                p,
                self.out_root,
                self.code,
                self.kept,
                self.fn,
                self.client.pool,
                key=f"point-{pid}-{time.monotonic_ns()}",
                pure=False,
            ): p
            for pid, p in todo.items()
        }
        try:
            for future in as_completed(futures):
                point = futures[future]
                try:
                    row = future.result()
                except Exception as exc:  # noqa: BLE001 - a dead worker is the point's error
                    run_dir = run_dir_of(self.out_root, point).resolve()
                    row = {
                        **base_row(point, run_dir, self.code),
                        "status": "error",
                        "error": f"the worker failed: {type(exc).__name__}: {exc}",
                    }
                self.store.add(row)
                self.done[point.point_id] = row
                self.tally.add(row)
                self.tally.ran += 1
                if not self.tally.arrivals_s and isinstance(row.get("wall_s"), float):
                    self.tally.first_wall_s = row["wall_s"]
                self.tally.arrivals_s.append(time.monotonic())
                if isinstance(row.get("wall_s"), float):
                    self.tally.run_wall_s.append(row["wall_s"])
                if row["status"] == "error":
                    self._progress.console.print(
                        f"[yellow]{point.point_id} error:[/] {row['error']}"
                    )
                self._progress.update(self._task, advance=1, **self._fields())
        except BaseException:
            with contextlib.suppress(Exception):
                client.cancel(list(futures), force=True)
            raise
        return {p.point_id: self.done[p.point_id] for p in points}
