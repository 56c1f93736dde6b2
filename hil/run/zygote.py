"""Warm starts of a run's processes: forks of a process that has done their imports.

A cold process of a run (`python -m rlrws.app.main --config FILE`) pays the interpreter's
start and its imports (NumPy, CasADi, asn1tools, Zenoh, the warner's filter stack)
before its `main` runs. A campaign's run process is itself a fork of a worker's fork server
(`hil.campaign.forkserver`) that has imported all of it (`warm`). Before it opens SUMO or a
Zenoh session, that run process forks a zygote (`Zygote.start`): a single-threaded copy
that waits for requests on a socket. For each process of the run the rig asks it for a
child, which becomes the process: its environment, its log file on stdout and stderr, a
new session, then the module's `main(argv)` and the console script's quick exit
(`rlrws.bus.process_exit.exit_after`: die-with-parent armed first). The process is fresh
state with the same entry point and the same settings file as a cold start, so its results
are the same.

A process that has not done those imports (`rlrws-hil run`, a single run from a fresh
interpreter) forks its zygote with `prepare=warm` (`run_launcher`): the zygote makes them
once, while the rig sets SUMO and the run's folder up, and every process of the run is a
fork of it, instead of five interpreters each importing its own stack. Each process's command
line (`ps`, `/proc/PID/cmdline`) is set to its program and arguments (`setproctitle`), so it
shows as the process it is, as a cold one would.

The rig must be the child's parent (it reaps it for its exit code, signals it, reads its
/proc state): the zygote forks an intermediate that forks the child and exits at once, and
the rig is a child subreaper (`PR_SET_CHILD_SUBREAPER`), so the orphan is re-parented to
the rig. The child waits for that before it arms die-with-parent on the rig.

A fork inherits its parent's exit handlers: the zygote drops them before it serves, so a
process does not run at its exit what the rig (or a test process that started the rig) had
registered for its own, such as removing its folders. What the zygote's `prepare` imports
registers stays, as it would in a cold process.

Fork safety: the zygote is forked from a process with one Python thread before any Zenoh
session exists (both checked: ZygoteError otherwise). `import zenoh` starts no thread (its
runtime is made when a process opens its first Zenoh session, in the child). The only other
threads are OpenBLAS's worker pools (NumPy's and SciPy's), which shut down at fork and
restart in the child (OpenBLAS's own fork handlers).
"""

from __future__ import annotations

import atexit
import contextlib
import ctypes
import gc
import importlib
import json
import os
import signal
import socket
import sys
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import Any, NoReturn

import setproctitle

from rlrws.bus.process_exit import exit_after, signal_on_parent_death
from rlrws.common.startup import gc_paused

_PR_SET_CHILD_SUBREAPER = 36
_REPARENT_TIMEOUT_S = 5.0
_ZENOH_THREAD_PREFIXES = ("acc-", "app-", "net-", "rx-", "tx-")

# setproctitle takes the memory of the process's argv and environment the first time it is
# called, and cannot once the environment has changed (a warm run's fork takes its caller's):
# take it at import, which a fork server and `rlrws-hil` do at their start.
setproctitle.getproctitle()


class ZygoteError(RuntimeError):
    """A zygote cannot be started here, or did not start a process."""


def warm() -> None:
    """What a process that forks zygotes does once: import the participants' modules, compile
    the ASN.1 schemas, parse the vehicle DBC, build the bus messages' JSON decoders, and build
    and warm up a throwaway warner core (its modules imported, the MPC's symbolic problems built).
    Nothing here opens a session or leaves a Python thread running. A warm-up that fails is
    reported on stderr and changes nothing else (each warner process then warms up its own
    core, as a cold one does). The participants' modules are the table's
    (`hil.run.participants.warm_modules`)."""
    from hil.run.participants import warm_modules

    for name in warm_modules():
        importlib.import_module(name)
    from rlrws.app.warmup import build_warner
    from rlrws.bus import dbc
    from rlrws.core.registry import warner_settings
    from rlrws.dot2 import schema as dot2_schema
    from rlrws.j2735 import schema as j2735_schema
    from rlrws.messages.base import prepare_decoders

    j2735_schema.spec()
    dot2_schema.spec()
    dbc.vehicle_dbc()  # the OBU's and the warner's CAN: 4-6 ms of cantools parsing each
    prepare_decoders()  # the truth's and the other bus messages' JSON decoders
    try:
        build_warner(warner_settings()).prepare()
    except Exception as exc:  # noqa: BLE001 - a warm-up is an optimisation, never a failure
        print(f"warner core warm-up failed (each run loads its own): {exc!r}", file=sys.stderr)
    gc.collect()


def _prctl(option: int, value: int) -> None:
    with contextlib.suppress(OSError, AttributeError):
        ctypes.CDLL(None, use_errno=True).prctl(option, value)


class ForkedProcess:
    """A process started by a zygote, re-parented to this process: `subprocess.Popen`'s
    `pid`, `returncode`, `poll`, `wait`, `send_signal` and `kill`; once reaped, also the CPU
    seconds it used (`cpu_s`, user + system, from `wait4`: what a run's CPU bench sums)."""

    def __init__(self, pid: int) -> None:
        self.pid = pid
        self.returncode: int | None = None
        self.cpu_s: float | None = None

    def _reap(self, options: int) -> None:
        pid, status, usage = os.wait4(self.pid, options)
        if pid:
            self.returncode = os.waitstatus_to_exitcode(status)
            self.cpu_s = usage.ru_utime + usage.ru_stime

    def poll(self) -> int | None:
        if self.returncode is None:
            self._reap(os.WNOHANG)
        return self.returncode

    def wait(self) -> int:
        if self.returncode is None:
            self._reap(0)
        assert self.returncode is not None
        return self.returncode

    def send_signal(self, sig: int) -> None:
        if self.poll() is None:
            os.kill(self.pid, sig)

    def kill(self) -> None:
        self.send_signal(signal.SIGKILL)


def zenoh_runtime_threads() -> list[str]:
    """The names of this process's threads that are Zenoh's runtime (`acc-0`, `net-0`, ...).
    They run in every process that has opened a session, closed or not; a fork has none
    of them, so a session opened in the fork never connects.
    Empty where /proc cannot be read."""
    try:
        tasks = os.listdir("/proc/self/task")
    except OSError:
        return []
    names = []
    for task in tasks:
        with contextlib.suppress(OSError):
            names.append(Path(f"/proc/self/task/{task}/comm").read_text().strip())
    return sorted(n for n in names if n.startswith(_ZENOH_THREAD_PREFIXES))


class Zygote:
    """The rig's end: `start` forks the zygote, `spawn` starts a process, `close` ends it."""

    def __init__(self, pid: int, sock: socket.socket) -> None:
        self.pid = pid
        self._sock = sock
        self._replies = sock.makefile("r", encoding="utf-8")

    @classmethod
    def start(cls, prepare: Callable[[], object] | None = None) -> Zygote:
        """Fork the zygote from this process (ZygoteError if it runs Python threads) and make
        this process the subreaper of the processes it starts. `prepare` (`warm`): what the
        zygote does once before it serves, while this process goes on (the first `spawn`
        waits for it), with its standard output sent nowhere (the MPC solver's banner) and
        what it made frozen for the GC (`gc_paused`)."""
        if threading.active_count() != 1:
            raise ZygoteError(
                f"a zygote is forked from a single-threaded process; this one runs "
                f"{threading.active_count()} threads"
            )
        runtime = zenoh_runtime_threads()
        if runtime:
            raise ZygoteError(
                f"a zygote is forked before the process opens a Zenoh session; this one runs "
                f"Zenoh's runtime ({', '.join(runtime)}), which its forks would lack"
            )
        _prctl(_PR_SET_CHILD_SUBREAPER, 1)
        ours, theirs = socket.socketpair()
        for stream in (sys.stdout, sys.stderr):
            stream.flush()
        pid = os.fork()
        if pid == 0:
            ours.close()
            _serve(theirs, os.getppid(), prepare)
        theirs.close()
        return cls(pid, ours)

    def spawn(
        self, module: str, argv: Sequence[str], env: dict[str, str], log_path: Path
    ) -> ForkedProcess:
        """Start `module.main(argv[1:])` as a process (argv[0]: its program name) with exactly
        `env`, its output appended to `log_path`, in a session of its own."""
        request = {"module": module, "argv": list(argv), "env": env, "log": str(log_path)}
        try:
            self._sock.sendall((json.dumps(request) + "\n").encode("utf-8"))
            line = self._replies.readline()
        except OSError as exc:
            raise ZygoteError(f"the zygote is gone: {exc}") from None
        if not line:
            raise ZygoteError(f"the zygote (pid {self.pid}) exited")
        reply = json.loads(line)
        if "error" in reply:
            raise ZygoteError(f"the zygote did not start {module}: {reply['error']}")
        return ForkedProcess(int(reply["pid"]))

    def close(self) -> None:
        """End the zygote (the processes it started run on) and reap it."""
        with contextlib.suppress(OSError):
            self._replies.close()
            self._sock.close()
        with contextlib.suppress(ChildProcessError):
            os.waitpid(self.pid, 0)

    def __enter__(self) -> Zygote:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


@contextlib.contextmanager
def run_launcher() -> Iterator[Zygote | None]:
    """The launcher of one run from a process that has not warmed up (`rlrws-hil run`): a
    zygote forked now that makes the participants' imports (`warm`) while the caller sets the
    run up. None where none can be forked (Python threads running, or Zenoh's runtime): the run
    then starts its processes cold. Enter it before anything starts a thread (a progress
    display) or opens a Zenoh session."""
    try:
        zygote = Zygote.start(prepare=warm)
    except ZygoteError:
        yield None
        return
    with zygote:
        yield zygote


def _serve(sock: socket.socket, rig: int, prepare: Callable[[], object] | None = None) -> NoReturn:
    """The zygote's loop: one process per request line, its pid (or an error) per reply."""
    code = 0
    try:
        atexit._clear()  # the exit handlers of the process forked from are its own, not its forks'
        signal.signal(signal.SIGTERM, signal.SIG_DFL)
        signal.signal(signal.SIGINT, signal.SIG_IGN)  # the rig's Ctrl-C is the rig's
        signal_on_parent_death(signal.SIGKILL)
        if os.getppid() != rig:
            os._exit(0)
        if prepare is not None:
            devnull = os.open(os.devnull, os.O_WRONLY)
            os.dup2(devnull, 1)
            os.close(devnull)
            with gc_paused():
                prepare()
        for line in sock.makefile("r", encoding="utf-8"):
            reply = _fork_one(json.loads(line), sock)
            sock.sendall((json.dumps(reply) + "\n").encode("utf-8"))
    except BaseException:  # noqa: BLE001 - the rig sees a closed socket
        code = 1
    finally:
        os._exit(code)


def _fork_one(request: dict[str, Any], sock: socket.socket) -> dict[str, Any]:
    """Fork an intermediate that forks the process and exits. The process leads a session
    of its own and then writes its pid; the reply goes once the intermediate is reaped (the
    process is then the rig's child, in its own session, as `Popen` leaves one)."""
    read_end, write_end = os.pipe()
    try:
        middle = os.fork()
    except OSError as exc:
        os.close(read_end)
        os.close(write_end)
        return {"error": str(exc)}
    if middle == 0:
        code = 0
        try:
            os.close(read_end)
            me = os.getpid()  # not the child's getppid(): by then it may be the rig already
            if os.fork() == 0:
                os.setsid()
                os.write(write_end, str(os.getpid()).encode("ascii"))
                os.close(write_end)
                _become(request, sock, me)
        except BaseException:  # noqa: BLE001 - no pid: the zygote answers with an error
            code = 1
        finally:
            os._exit(code)
    os.close(write_end)
    with os.fdopen(read_end, "rb") as pipe:  # until the process and the intermediate close it
        text = pipe.read().decode("ascii")
    os.waitpid(middle, 0)
    return {"pid": int(text)} if text else {"error": "the fork of the process failed"}


def _become(request: dict[str, Any], sock: socket.socket, middle: int) -> NoReturn:
    """In the fork: turn into the requested process (never returns)."""
    try:
        os.close(sock.detach())  # not the zygote's socket: the rig sees it close with the zygote
        deadline = time.monotonic() + _REPARENT_TIMEOUT_S
        while os.getppid() == middle and time.monotonic() < deadline:
            time.sleep(0.0005)  # the intermediate exits at once; then the rig is the parent
        log = os.open(request["log"], os.O_WRONLY | os.O_CREAT | os.O_APPEND, 0o644)
        os.dup2(log, 1)
        os.dup2(log, 2)
        os.close(log)
        for stream in (sys.stdout, sys.stderr):  # as PYTHONUNBUFFERED: every line at once
            stream.reconfigure(line_buffering=True)  # type: ignore[union-attr]
        signal.signal(signal.SIGTERM, signal.SIG_DFL)
        signal.signal(signal.SIGINT, signal.default_int_handler)
        sys.argv = list(request["argv"])
        setproctitle.setproctitle(" ".join(sys.argv))
        os.environ.clear()
        os.environ.update(request["env"])
        main = importlib.import_module(request["module"]).main
    except BaseException:  # noqa: BLE001 - the log says why; the rig sees the exit code
        import traceback

        traceback.print_exc()
        os._exit(1)
    args = sys.argv[1:]
    exit_after(lambda: main(args))  # type: ignore[no-any-return]
