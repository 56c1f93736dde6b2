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
"""

from __future__ import annotations

import contextlib
import ctypes
import importlib
import json
import os
import pickle
import signal
import subprocess
import sys
import threading
import traceback
from collections.abc import Callable
from pathlib import Path
from typing import IO, Any

from rlrws.bus.process_exit import PARENT_ENV, die_with_parent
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
_PR_SET_PDEATHSIG = 1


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
        with contextlib.suppress(OSError, AttributeError):
            ctypes.CDLL(None, use_errno=True).prctl(_PR_SET_PDEATHSIG, signal.SIGTERM)
        signal.signal(signal.SIGTERM, _interrupt)
        signal.signal(signal.SIGINT, signal.default_int_handler)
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


def serve() -> None:
    """The server's loop: one fork per line of stdin, one reply line per fork."""
    proto = os.fdopen(os.dup(1), "w")
    os.dup2(2, 1)  # nothing but replies on the protocol's stream
    signal.signal(signal.SIGTERM, _interrupt)
    with gc_paused():  # the imports' objects, frozen, stay out of every child's collections
        for name in WARM_MODULES:
            importlib.import_module(name)
        from hil.run.zygote import warm

        warm()
    die_with_parent()  # armed after the imports, as every process of a run
    print(json.dumps({"ready": True, "threads": threading.active_count()}), file=proto, flush=True)
    try:
        for line in sys.stdin:
            request = json.loads(line)
            pid = os.fork()
            if pid == 0:
                _child(request, proto)
            _, status = os.waitpid(pid, 0)
            print(json.dumps({"exit": os.waitstatus_to_exitcode(status)}), file=proto, flush=True)
    except KeyboardInterrupt:
        pass


class ForkServerDied(RuntimeError):
    """The server process is gone (killed, or its worker is stopping)."""


class ForkServer:
    """The client end, in a worker: start the server, send requests, read the replies."""

    def __init__(self, log_path: Path, scratch: Path) -> None:
        log_path.parent.mkdir(parents=True, exist_ok=True)
        scratch.mkdir(parents=True, exist_ok=True)
        self.scratch = scratch
        self._log = open(log_path, "ab")  # noqa: SIM115 - the server's lifetime
        env = {**os.environ, PARENT_ENV: str(os.getpid())}
        self._proc = subprocess.Popen(
            [sys.executable, "-m", "hil.campaign.forkserver"],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            stderr=self._log,
            env=env,
            text=True,
        )
        hello = self._reply()
        self.threads = int(hello.get("threads", 0))
        self._count = 0

    def _reply(self) -> dict[str, Any]:
        assert self._proc.stdout is not None
        line = self._proc.stdout.readline()
        if not line:
            raise ForkServerDied(f"the fork server exited with code {self._proc.wait()}")
        return json.loads(line)  # type: ignore[no-any-return]

    def alive(self) -> bool:
        return self._proc.poll() is None

    def call(self, fn: str, *args: Any) -> tuple[int, Any]:
        """Run `fn(*args)` in a fresh fork: (its exit code, what it returned or None)."""
        self._count += 1
        stem = self.scratch / f"{os.getpid()}-{threading.get_ident()}-{self._count}"
        args_path, result_path = stem.with_suffix(".args"), stem.with_suffix(".result")
        args_path.write_bytes(pickle.dumps(args))
        result_path.unlink(missing_ok=True)
        request = {"fn": fn, "args": str(args_path), "result": str(result_path)}
        assert self._proc.stdin is not None
        try:
            self._proc.stdin.write(json.dumps(request) + "\n")
            self._proc.stdin.flush()
        except (BrokenPipeError, OSError):
            raise ForkServerDied("the fork server is gone") from None
        code = int(self._reply()["exit"])
        try:
            result = pickle.loads(result_path.read_bytes()) if result_path.exists() else None
        finally:
            args_path.unlink(missing_ok=True)
            result_path.unlink(missing_ok=True)
        return code, result

    def close(self) -> None:
        if self._proc.stdin is not None:
            with contextlib.suppress(OSError):
                self._proc.stdin.close()
        try:
            self._proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            self._proc.kill()
            self._proc.wait()
        self._log.close()


if __name__ == "__main__":
    serve()
