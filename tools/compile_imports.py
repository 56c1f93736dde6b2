"""Import every module of the project once, so that Python writes the bytecode of each and
of everything they import (`make compiled`); with `--tests`, what the tests import from outside
the project and pytest's plugins instead (`make test`).

The dependencies install without byte-compiling (`pip install --no-compile`): most of the
2 GB they unpack is never imported, and compiling it all is most of an install's time. What
the project imports is compiled here, once, so that a run's five processes do not each
compile the same modules on their first start, and so that they start as fast where
PYTHONDONTWRITEBYTECODE is set for them. The tests' own dependencies (pytest, hypothesis,
Playwright, ...) likewise: else each pytest-xdist worker compiles them again as it collects. A
module a function imports later is compiled the first time one does (where bytecode is written:
the Makefile writes it for its commands).
"""

from __future__ import annotations

import argparse
import ast
import importlib
import importlib.metadata
import pkgutil
import sys
from pathlib import Path

PACKAGES = ("rlrws", "hil", "rsu_sim", "obu_sim")
ROOT = Path(__file__).resolve().parents[1]


def project_modules() -> list[str]:
    """Every module of the project's packages but the `__main__`s."""
    return [
        info.name
        for package in PACKAGES
        for info in pkgutil.walk_packages(importlib.import_module(package).__path__, package + ".")
        if not info.name.endswith(".__main__")
    ]


def test_dependencies(tests: Path) -> list[str]:
    """The modules the test files import by absolute name from outside the project, the
    standard library and the tests' own folders (`support`), at any depth of their code."""
    local = set(PACKAGES) | {p.stem for p in tests.rglob("*.py")} | {"tests"}
    local |= {p.name for p in tests.rglob("*") if p.is_dir()}
    names: set[str] = set()
    for path in tests.rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Import):
                names.update(alias.name for alias in node.names)
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names.add(node.module)
    return sorted(
        n
        for n in names
        if (top := n.partition(".")[0]) not in local and top not in sys.stdlib_module_names
    )


def pytest_modules() -> list[str]:
    """pytest's own modules and those of the plugins installed for it (its `pytest11` entry
    points: xdist, pytest-timeout, hypothesis's, ...)."""
    import _pytest

    names = [info.name for info in pkgutil.walk_packages(_pytest.__path__, "_pytest.")]
    names += [ep.module for ep in importlib.metadata.entry_points(group="pytest11")]
    return ["pytest", *names]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--tests", action="store_true", help="the tests' dependencies and pytest's plugins"
    )
    if not parser.parse_args(argv).tests:
        names = project_modules()
        for name in names:
            importlib.import_module(name)
        print(f"compile_imports: {len(names)} modules of the project, {len(sys.modules)} in all")
        return 0
    names = test_dependencies(ROOT / "tests") + pytest_modules()
    imported = 0
    for name in names:
        try:
            importlib.import_module(name)
            imported += 1
        except ImportError:  # an optional dependency a test skips without
            pass
    print(f"compile_imports: {imported} modules of the tests and pytest, {len(sys.modules)} in all")
    return 0


if __name__ == "__main__":
    sys.exit(main())
