"""exit_after: the exit code, buffered output and exit handlers survive the quick exit."""

from __future__ import annotations

import subprocess
import sys
import textwrap

import pytest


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
