"""tools/compile_imports.py: every module of the project imports, and importing prints nothing."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
PACKAGES = ("rlrws", "hil", "rsu_sim", "obu_sim")


def _modules_on_disk() -> int:
    """The project's modules as files: each .py but the `__main__`s (a package is its
    `__init__.py`, the top-level ones not counted) and each extension module (the J2735 codec,
    where it is built), its build folder left out."""
    files = [
        p
        for package in PACKAGES
        for pattern in ("*.py", "*.so")
        for p in (ROOT / package).rglob(pattern)
        if "_build" not in p.parts and p.name != "__main__.py"
    ]
    return sum(1 for p in files if p.parent != ROOT / p.parent.name or p.name != "__init__.py")


def test_every_module_of_the_project_imports_quietly() -> None:
    res = subprocess.run(
        [sys.executable, str(ROOT / "tools" / "compile_imports.py")],
        capture_output=True, text=True, timeout=300, check=False, cwd=ROOT,
    )  # fmt: skip
    assert res.returncode == 0, res.stderr
    (line,) = res.stdout.strip().splitlines()  # no module prints when it is imported
    assert line.startswith(f"compile_imports: {_modules_on_disk()} modules of the project"), line
