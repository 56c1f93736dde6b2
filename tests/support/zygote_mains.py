"""A process's `main` for the zygote's tests, and the rig they run in
(`python -m support.zygote_mains OUT`): the zygote is forked from a single-threaded process,
which pytest's need not be."""

from __future__ import annotations

import atexit
import json
import os
import signal
import sys
import threading
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from hil.run.processes import ManagedProcess, WarmStart
from hil.run.zygote import Zygote, ZygoteError
from rlrws.bus.config import BusSettings, free_port, open_session

BURN_CPU_S = 0.2
PREPARE_BANNER = "the zygote's preparation printed this"
RIG_EXIT_MARK = "rig-exit-handler-ran-in-"
prepared: list[str] = []
"""What the zygote's `prepare` did: its forks see it."""


def _prepare() -> None:
    print(PREPARE_BANNER)  # as the MPC solver's banner: on nobody's output
    prepared.append("warm")


def main(argv: Sequence[str]) -> int:
    """`echo`: print what the process sees, exit 3; `burn`: use 0.2 s of CPU, exit 0;
    `sleep`: until a signal; `graceful`: until SIGTERM, then exit 0."""
    if argv[0] == "burn":
        while time.process_time() < BURN_CPU_S:
            pass
        return 0
    if argv[0] == "echo":
        seen = {
            "argv": list(argv),
            "sys_argv": sys.argv,
            "env": os.environ.get("ZYGOTE_TEST"),
            "parent_env": os.environ.get("RLRWS_DIE_WITH_PARENT"),
            "ppid": os.getppid(),
            "session_leader": os.getsid(0) == os.getpid(),
            "sigint": signal.getsignal(signal.SIGINT) is signal.default_int_handler,
            "cmdline": Path("/proc/self/cmdline").read_bytes().decode().replace("\0", " "),
            "prepared": prepared,
        }
        print(json.dumps(seen))
        return 3
    done: list[int] = []
    if argv[0] == "graceful":
        signal.signal(signal.SIGTERM, lambda *_: done.append(1))
    print("up")
    while not done:
        time.sleep(0.01)
    return 0


def _warm(z: Zygote, out: Path, name: str, *args: str, module: str = __name__) -> ManagedProcess:
    proc = ManagedProcess(
        name,
        ["not-executed"],
        out / f"{name}.log",
        {"ZYGOTE_TEST": name},
        WarmStart(module, ("prog", *args)),
        z,
    )
    proc.start()
    return proc


def _exit_code(proc: ManagedProcess) -> int | None:
    """The code the process exits with by itself."""
    deadline = time.monotonic() + 20
    while proc.alive():
        assert time.monotonic() < deadline, proc.log_tail()
        time.sleep(0.01)
    return proc.stop()


def _wait_up(proc: ManagedProcess) -> None:
    deadline = time.monotonic() + 20
    while "up" not in proc.log_tail():
        assert time.monotonic() < deadline, proc.log_tail()
        time.sleep(0.01)


def _rig_exit_handler(out: Path) -> None:
    """The rig's own exit handler (a folder's removal): it must run in no process of the rig."""
    (out / f"{RIG_EXIT_MARK}{os.getpid()}").touch()


def drive(out: Path) -> dict[str, Any]:
    """Start warm processes as a rig does and report what came of each."""
    report: dict[str, Any] = {"rig_pid": os.getpid()}
    atexit.register(_rig_exit_handler, out)  # the rig is killed at the end: it never runs here
    with Zygote.start() as z:
        echo = _warm(z, out, "echo", "echo", "--flag")
        report["echo_code"] = _exit_code(echo)
        report["echo"] = json.loads(echo.log_tail(1))
        burner = z.spawn(__name__, ("prog", "burn"), dict(os.environ), out / "burn.log")
        report["burn_code"] = burner.wait()
        report["burn_cpu_s"] = burner.cpu_s
        graceful = _warm(z, out, "graceful", "graceful")
        _wait_up(graceful)
        report["graceful_code"] = graceful.stop()
        sleeper = _warm(z, out, "sleep", "sleep")
        _wait_up(sleeper)
        os.kill(sleeper.pid, signal.SIGSTOP)
        time.sleep(0.2)
        report["stopped_state"] = sleeper.state().value
        report["killed_code"] = sleeper.kill()
        report["exited_state"] = sleeper.state().value
        missing = _warm(z, out, "missing", "x", module="no_such_module_here")
        report["missing_code"] = _exit_code(missing)
        report["missing_log"] = missing.log_tail()
        orphan = _warm(z, out, "orphan", "sleep")
        _wait_up(orphan)
        report["orphan_pid"] = orphan.pid
    with Zygote.start(prepare=_prepare) as z:
        echo = _warm(z, out, "prepared", "echo")
        report["prepared_code"] = _exit_code(echo)
        report["prepared"] = json.loads(echo.log_tail(1))["prepared"]
    report["rig_exit_handler_ran_in"] = [p.name for p in out.glob(RIG_EXIT_MARK + "*")]
    thread = threading.Thread(target=time.sleep, args=(0.5,), daemon=True)
    thread.start()
    try:
        Zygote.start()
    except ZygoteError as exc:
        report["threaded"] = str(exc)
    thread.join()
    bus = BusSettings(endpoints=[f"tcp/127.0.0.1:{free_port()}"], listen=True, mode="peer")
    open_session(bus).close()  # Zenoh's runtime stays
    try:
        Zygote.start()
    except ZygoteError as exc:
        report["zenoh"] = str(exc)
    return report


if __name__ == "__main__":
    folder = Path(sys.argv[1])
    (folder / "report.json").write_text(json.dumps(drive(folder)))
    sys.stdout.flush()
    os.kill(os.getpid(), signal.SIGKILL)  # the rig dies: the orphan must die with it
