"""exit_after: the exit code, buffered output and exit handlers survive the quick exit; a rig's
child dies with the rig."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from rlrws.bus.process_exit import EXIT_PARENT_GONE

pytestmark = pytest.mark.processes


def run_script(body: str) -> subprocess.CompletedProcess[str]:
    code = textwrap.dedent(
        """
        import atexit, logging, sys
        from rlrws.bus.process_exit import exit_after
        """
    ) + textwrap.dedent(body)
    return subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=60, check=False
    )


def test_code_output_and_exit_handlers_are_kept() -> None:
    res = run_script(
        """
        atexit.register(lambda: print("handler ran"))
        def main():
            sys.stdout.write("buffered, no newline")  # still in the buffer at the exit
            logging.basicConfig(stream=sys.stderr)
            logging.getLogger("x").warning("logged")
            return 3
        exit_after(main)
        print("not reached")
        """
    )
    assert res.returncode == 3
    assert res.stdout.startswith("buffered, no newline")
    assert "handler ran" in res.stdout
    assert "not reached" not in res.stdout
    assert "logged" in res.stderr


@pytest.mark.parametrize(
    ("raise_", "code", "stderr"),
    [
        ("SystemExit(2)", 2, ""),
        ("SystemExit()", 0, ""),
        ("SystemExit('bad key x')", 1, "bad key x"),
    ],
)
def test_system_exit_gives_the_code_python_would(raise_: str, code: int, stderr: str) -> None:
    res = run_script(
        f"""
        def main():
            raise {raise_}
        exit_after(main)
        """
    )
    assert res.returncode == code
    assert stderr in res.stderr


def test_an_uncaught_error_keeps_its_traceback() -> None:
    res = run_script(
        """
        def main():
            raise RuntimeError("boom")
        exit_after(main)
        """
    )
    assert res.returncode == 1
    assert "RuntimeError: boom" in res.stderr


def test_an_uncaught_error_leaves_without_the_teardown() -> None:
    """Its exit handlers run, its traceback is printed, and the interpreter is not torn down:
    a teardown would wait for the thread that never ends (and with a Zenoh session open can
    abort in Zenoh's runtime)."""
    res = run_script(
        """
        import threading
        atexit.register(lambda: print("handler ran"))
        def main():
            threading.Thread(target=threading.Event().wait).start()  # never ends, not a daemon
            raise RuntimeError("boom")
        exit_after(main)
        """
    )
    assert res.returncode == 1
    assert "RuntimeError: boom" in res.stderr and "handler ran" in res.stdout


CHILD = textwrap.dedent(
    """
    import os, signal, sys, time
    from rlrws.bus.process_exit import exit_after
    def main():
        signal.signal(signal.SIGTERM, lambda *_: (print("got SIGTERM", flush=True), os._exit(7)))
        print("child up", os.environ.get("RLRWS_DIE_WITH_PARENT"), flush=True)
        time.sleep(30)
        return 0
    exit_after(main)
    """
)


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="PR_SET_PDEATHSIG is Linux's")
def test_a_rigs_child_gets_sigterm_when_the_rig_dies(tmp_path: Path) -> None:
    """The rig (here a stand-in process) names itself; killed with SIGKILL, it cannot stop its
    children, and the child is told by the kernel instead."""
    out = tmp_path / "child.out"
    rig = textwrap.dedent(
        f"""
        import os, subprocess, sys, time
        env = dict(os.environ, RLRWS_DIE_WITH_PARENT=str(os.getpid()))
        subprocess.Popen([sys.executable, "-c", {CHILD!r}], env=env,
                         stdout=open({str(out)!r}, "w"))
        time.sleep(30)
        """
    )

    def said() -> str:
        return out.read_text() if out.exists() else ""

    stand_in = subprocess.Popen([sys.executable, "-c", rig])
    try:
        deadline = time.monotonic() + 20
        while "child up" not in said():
            assert time.monotonic() < deadline, "the child did not start"
            time.sleep(0.02)
        assert said().startswith("child up None")  # the variable is not passed on
        stand_in.send_signal(signal.SIGKILL)
        stand_in.wait()
        while "got SIGTERM" not in said():
            assert time.monotonic() < deadline, "the child outlived the rig"
            time.sleep(0.02)
    finally:
        stand_in.kill()
        stand_in.wait()


def test_a_child_whose_rig_is_gone_does_not_start() -> None:
    env = dict(os.environ, RLRWS_DIE_WITH_PARENT="1")  # pid 1 is not our parent
    res = subprocess.run(
        [sys.executable, "-c", CHILD], env=env, capture_output=True, text=True, timeout=60
    )
    assert res.returncode == EXIT_PARENT_GONE
    assert "parent process 1 is gone: not starting" in res.stderr
    assert "child up" not in res.stdout
