"""A worker's fork server: the heavy imports once, a fresh forked process for every run.

A run's rig process imports libsumo, Zenoh, NumPy, pydantic and matplotlib before it does
anything; a fresh interpreter per run pays that each time. Each campaign worker (a dask
worker thread) starts one server, `python -m hil.campaign.forkserver`: a single-threaded
process that imports all of it, then reads one request per line on stdin and forks a child
per request. The child is fresh state with the same entry points (`hil.run.rig.run_scenario`
starts the warner and the simulators as their own processes, as ever, but as forks of a
zygote forked from the child: `hil.run.zygote`, warmed up here once); it writes its result
as a pickle and exits, and the server answers with the child's exit code. A child that
crashes (a signal, an exit without a result) is the point's crash: `ForkServer.call` says so
and the caller retries it once.

The server dies with the worker that started it and each child with the server
(`PR_SET_PDEATHSIG`); SIGTERM or SIGINT in a child is a KeyboardInterrupt, so the rig stops
its processes as on Ctrl-C. Protocol replies go on a copy of the original stdout; the server's
and the children's own output goes to stderr (the worker's log file).

A campaign on its embedded cluster makes the imports once, not once a worker: its `ForkPool`
(`python -m hil.campaign.forkserver --pool SOCKET`) warms up while the cluster starts and
forks a server for each worker that connects to its Unix socket. Such a server speaks the
same protocol over the connection (its first line names its log); not its worker's child, it
watches the connection while a child runs and ends the child (SIGTERM) if the worker hangs
up, as the death of a worker's own server would.
"""

from __future__ import annotations

import contextlib
import importlib
import json
import os
import pickle
import select
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
import traceback
from collections.abc import Callable
from pathlib import Path
from typing import IO, Any

from rlrws.bus import thread_states
from rlrws.bus.process_exit import PARENT_ENV, die_with_parent, signal_on_parent_death
from rlrws.common.startup import gc_paused

WARM_MODULES = (
    "hil.run.rig",
    "hil.campaign.runner",
    "hil.writeup.run_report",
    "hil.sim.sumo",
    "libsumo",
    "matplotlib.pyplot",
    "scipy.stats",
)
"""What the server imports once (the rig process's start-up); then `hil.run.zygote.warm`, the
start-up of the run's own processes, which each run's zygote forks warm."""


def _interrupt(_signum: int, _frame: object) -> None:
    raise KeyboardInterrupt


def resolve(name: str) -> Callable[..., Any]:
    """`module:function` to the function."""
    module, _, function = name.partition(":")
    return getattr(importlib.import_module(module), function)  # type: ignore[no-any-return]


def _child(request: dict[str, Any], proto: IO[str]) -> None:
    """In the fork: run the request's function and pickle what it returns; never returns."""
    code = 0
    try:
        proto.close()
        signal_on_parent_death(signal.SIGTERM)
        signal.signal(signal.SIGTERM, _interrupt)
        signal.signal(signal.SIGINT, signal.default_int_handler)
        thread_states.keep()  # the child ends with os._exit, never a teardown
        args = pickle.loads(Path(request["args"]).read_bytes())
        result = resolve(request["fn"])(*args)
        out = Path(request["result"])
        tmp = out.with_name(out.name + ".tmp")
        tmp.write_bytes(pickle.dumps(result))
        tmp.replace(out)
    except KeyboardInterrupt:
        code = 130
    except BaseException:  # noqa: BLE001 - reported as the child's failure
        traceback.print_exc()
        code = 1
    finally:
        with contextlib.suppress(Exception):
            sys.stdout.flush()
            sys.stderr.flush()
        os._exit(code)


def _warm_up() -> None:
    with gc_paused():  # the imports' objects, frozen, stay out of every child's collections
        for name in WARM_MODULES:
            importlib.import_module(name)
        from hil.run.zygote import warm

        warm()


def _serve_requests(requests: IO[str], proto: IO[str], client: socket.socket | None) -> None:
    """One fork per request line, one reply line per fork. With `client` (a pool's
    connection), a client that goes away while a fork runs ends that fork as a worker's death
    ends the fork of its own server (SIGTERM), and then this server."""
    print(json.dumps({"ready": True, "threads": threading.active_count()}), file=proto, flush=True)
    try:
        for line in requests:
            request = json.loads(line)
            pid = os.fork()
            if pid == 0:
                _child(request, proto)
            status = _wait(pid) if client is None else _wait_or_hang_up(pid, client)
            print(json.dumps({"exit": os.waitstatus_to_exitcode(status)}), file=proto, flush=True)
    except KeyboardInterrupt:
        pass


def _wait(pid: int) -> int:
    return os.waitpid(pid, 0)[1]


def _wait_or_hang_up(pid: int, client: socket.socket) -> int:
    """The fork's wait status; KeyboardInterrupt once it is ended because `client` hung up."""
    pidfd = os.pidfd_open(pid)
    watched: list[Any] = [pidfd, client]
    try:
        while True:
            ready, _, _ = select.select(watched, [], [])
            if pidfd in ready:
                return _wait(pid)
            if client.recv(1, socket.MSG_PEEK):
                watched = [pidfd]  # a request ahead of its turn: read once this fork is done
                continue
            os.kill(pid, signal.SIGTERM)  # the worker is gone: its point stops as on Ctrl-C
            _wait(pid)
            raise KeyboardInterrupt
    finally:
        os.close(pidfd)


def serve() -> None:
    """A worker's own server: one fork per line of stdin, one reply line per fork."""
    proto = os.fdopen(os.dup(1), "w")
    os.dup2(2, 1)  # nothing but replies on the protocol's stream
    signal.signal(signal.SIGTERM, _interrupt)
    _warm_up()
    die_with_parent()  # armed after the imports, as every process of a run
    _serve_requests(sys.stdin, proto, None)


def serve_pool(path: str) -> None:
    """The campaign's pool (`ForkPool`): warm up once, then fork a server for each worker that
    connects on the Unix socket `path`. Listening before the warm-up, it queues the workers
    that come early; a server's first line names its log (`ForkServer`), then it serves its
    worker as `serve` does over stdin, and it dies with the pool as the pool with the
    campaign. Ctrl-C is the campaign's to answer: the pool ignores SIGINT (the points' forks
    take it back), as a worker's own server does."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, _interrupt)
    listener = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    listener.bind(path)
    listener.listen(64)
    _warm_up()
    die_with_parent()
    pool = os.getpid()
    try:
        while True:
            conn, _ = listener.accept()
            _reap()
            if os.fork() == 0:
                listener.close()
                _serve_connection(conn, pool)
            conn.close()
    except KeyboardInterrupt:
        pass


def _reap() -> None:
    """Reap the servers whose worker is done (the pool forks one per connection)."""
    with contextlib.suppress(ChildProcessError):
        while os.waitpid(-1, os.WNOHANG)[0]:
            pass


def _serve_connection(conn: socket.socket, pool: int) -> None:
    """In the pool's fork: serve one worker on `conn`; never returns."""
    code = 0
    try:
        signal_on_parent_death(signal.SIGTERM)
        if os.getppid() != pool:
            os._exit(0)
        requests = conn.makefile("r", encoding="utf-8")
        proto = conn.makefile("w", encoding="utf-8")
        hello = requests.readline()
        if not hello:
            os._exit(0)
        log = os.open(json.loads(hello)["log"], os.O_WRONLY | os.O_CREAT | os.O_APPEND, 0o644)
        os.dup2(log, 1)
        os.dup2(log, 2)
        os.close(log)
        _serve_requests(requests, proto, conn)
    except BaseException:  # noqa: BLE001 - the worker sees the connection close
        traceback.print_exc()
        code = 1
    finally:
        os._exit(code)


class ForkServerDied(RuntimeError):
    """The server process is gone (killed, or its worker is stopping)."""


class ForkPool:
    """A campaign's warm parent of its workers' fork servers (`serve_pool`), started before
    its cluster: the imports are made once a campaign, not once a worker, and while the
    cluster starts. `path` is the Unix socket a worker's `ForkServer(..., pool=path)` connects
    to, in a folder of this user's only."""

    def __init__(self, log_path: Path) -> None:
        log_path.parent.mkdir(parents=True, exist_ok=True)
        self._dir = Path(tempfile.mkdtemp(prefix="rlrws-pool-"))  # mode 0700
        self.path = self._dir / "pool.sock"
        with open(log_path, "ab") as log:
            self._proc = subprocess.Popen(
                [sys.executable, "-m", "hil.campaign.forkserver", "--pool", str(self.path)],
                stdin=subprocess.DEVNULL,
                stdout=log,
                stderr=log,
                env={**os.environ, PARENT_ENV: str(os.getpid())},
            )

    def close(self) -> None:
        """End the pool (its servers end with it) and remove its socket."""
        self._proc.terminate()
        try:
            self._proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            self._proc.kill()
            self._proc.wait()
        shutil.rmtree(self._dir, ignore_errors=True)

    def __enter__(self) -> ForkPool:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


POOL_WAIT_S = 10.0
"""How long a worker waits for a pool's socket to appear (the pool binds it at its start)."""


def _connect(path: Path) -> socket.socket:
    """A connection to the pool at `path`; OSError if there is none to be had."""
    deadline = time.monotonic() + POOL_WAIT_S
    while True:
        sock = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
        try:
            sock.connect(str(path))
            return sock
        except (FileNotFoundError, ConnectionRefusedError):
            sock.close()
            if time.monotonic() > deadline:
                raise
            time.sleep(0.02)


class ForkServer:
    """The client end, in a worker: start the server (or, with `pool`, have the campaign's
    pool fork one: OSError if it cannot be reached), send requests, read the replies."""

    def __init__(self, log_path: Path, scratch: Path, pool: Path | None = None) -> None:
        log_path.parent.mkdir(parents=True, exist_ok=True)
        scratch.mkdir(parents=True, exist_ok=True)
        self.scratch = scratch
        self._proc: subprocess.Popen[str] | None = None
        self._sock: socket.socket | None = None
        if pool is not None:
            self._sock = _connect(pool)
            self._replies: IO[str] = self._sock.makefile("r", encoding="utf-8")
            self._requests: IO[str] = self._sock.makefile("w", encoding="utf-8")
            self._send({"log": str(log_path)})
        else:
            with open(log_path, "ab") as log:
                self._proc = subprocess.Popen(
                    [sys.executable, "-m", "hil.campaign.forkserver"],
                    stdin=subprocess.PIPE,
                    stdout=subprocess.PIPE,
                    stderr=log,
                    env={**os.environ, PARENT_ENV: str(os.getpid())},
                    text=True,
                )
            assert self._proc.stdin is not None and self._proc.stdout is not None
            self._replies, self._requests = self._proc.stdout, self._proc.stdin
        hello = self._reply()
        self.threads = int(hello.get("threads", 0))
        self._count = 0

    def _send(self, message: dict[str, Any]) -> None:
        try:
            self._requests.write(json.dumps(message) + "\n")
            self._requests.flush()
        except OSError:
            raise ForkServerDied("the fork server is gone") from None

    def _reply(self) -> dict[str, Any]:
        try:
            line = self._replies.readline()
        except OSError:
            line = ""
        if not line:
            if self._proc is None:
                raise ForkServerDied("the pool's fork server closed its connection")
            raise ForkServerDied(f"the fork server exited with code {self._proc.wait()}")
        return json.loads(line)  # type: ignore[no-any-return]

    def alive(self) -> bool:
        if self._proc is not None:
            return self._proc.poll() is None
        assert self._sock is not None
        if self._sock.fileno() < 0:
            return False
        ready, _, _ = select.select([self._sock], [], [], 0)
        return not ready  # between calls the server sends nothing: readable is its hang-up

    def call(self, fn: str, *args: Any) -> tuple[int, Any]:
        """Run `fn(*args)` in a fresh fork: (its exit code, what it returned or None)."""
        self._count += 1
        stem = self.scratch / f"{os.getpid()}-{threading.get_ident()}-{self._count}"
        args_path, result_path = stem.with_suffix(".args"), stem.with_suffix(".result")
        args_path.write_bytes(pickle.dumps(args))
        result_path.unlink(missing_ok=True)
        self._send({"fn": fn, "args": str(args_path), "result": str(result_path)})
        code = int(self._reply()["exit"])
        try:
            result = pickle.loads(result_path.read_bytes()) if result_path.exists() else None
        finally:
            args_path.unlink(missing_ok=True)
            result_path.unlink(missing_ok=True)
        return code, result

    def close(self) -> None:
        with contextlib.suppress(OSError):
            self._requests.close()
        if self._sock is not None:
            with contextlib.suppress(OSError):
                self._replies.close()
                self._sock.close()
            return
        assert self._proc is not None
        try:
            self._proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            self._proc.kill()
            self._proc.wait()


if __name__ == "__main__":
    if sys.argv[1:2] == ["--pool"]:
        serve_pool(sys.argv[2])
    else:
        serve()
