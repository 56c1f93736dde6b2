"""rlrws.common.startup: the GC paused while a process imports, then what exists frozen."""

from __future__ import annotations

import gc
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from rlrws.common.startup import gc_paused, run_script


def test_the_gc_is_off_in_the_block_and_what_exists_is_frozen_after() -> None:
    assert gc.isenabled()
    before = gc.get_freeze_count()
    made = [[] for _ in range(1000)]
    with gc_paused():
        assert not gc.isenabled()
    assert gc.isenabled()
    assert gc.get_freeze_count() >= before + len(made)
    gc.unfreeze()


def test_a_gc_that_was_off_stays_off() -> None:
    gc.disable()
    try:
        with gc_paused():
            pass
        assert not gc.isenabled()
    finally:
        gc.enable()
        gc.unfreeze()


def test_the_gc_comes_back_when_the_block_raises() -> None:
    with pytest.raises(ImportError), gc_paused():
        raise ImportError("no such module")
    assert gc.isenabled()
    gc.unfreeze()


def test_a_script_imports_its_module_with_the_gc_off_then_runs_its_cli(tmp_path: Path) -> None:
    (tmp_path / "tool.py").write_text(
        textwrap.dedent(
            """
            import gc
            import sys
            IMPORTED_WITH_GC = gc.isenabled()

            def cli():
                print(IMPORTED_WITH_GC, gc.isenabled(), gc.get_freeze_count() > 0)
                sys.exit(3)
            """
        )
    )
    code = "from rlrws.common.startup import run_script; run_script('tool')"
    res = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=60,
        cwd=tmp_path, env={"PYTHONPATH": str(tmp_path)}, check=False,
    )  # fmt: skip
    assert res.returncode == 3, res.stderr
    assert res.stdout.split() == ["False", "True", "True"]


def test_run_script_names_a_cli_that_returns() -> None:
    module = type(sys)("returning_tool")
    module.cli = lambda: None  # type: ignore[attr-defined]
    sys.modules["returning_tool"] = module
    try:
        with pytest.raises(SystemExit, match="returning_tool.cli returned"):
            run_script("returning_tool")
    finally:
        del sys.modules["returning_tool"]
        gc.unfreeze()
