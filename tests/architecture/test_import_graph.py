"""The import graph of the project's own packages: no loop, and the layers as documented in
docs/architecture.md (the warner below the rig, the simulators beside it, `rlrws.common` at
the bottom)."""

from __future__ import annotations

import ast
from collections.abc import Iterator
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
TOP_LEVEL = ("rlrws", "rsu_sim", "obu_sim", "hil")


def _modules() -> Iterator[tuple[str, Path]]:
    for top in TOP_LEVEL:
        for path in sorted((ROOT / top).rglob("*.py")):
            parts = path.relative_to(ROOT).with_suffix("").parts
            if parts[-1] == "__init__":
                parts = parts[:-1]
            yield ".".join(parts), path


def _package(module: str, is_package: bool) -> str:
    return module if is_package else module.rpartition(".")[0]


def _imports(module: str, path: Path) -> set[str]:
    """The project's modules that `module` imports (at any depth of its code)."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    package = _package(module, path.name == "__init__.py")
    found: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                head = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join([*head, base] if base else head)
            found.add(base)
            found.update(f"{base}.{alias.name}" for alias in node.names)
    return {m for m in found if m.split(".")[0] in TOP_LEVEL}


MODULES = dict(_modules())
GRAPH = {m: {i for i in _imports(m, p) if i in MODULES} for m, p in MODULES.items()}


def _package_of(module: str) -> str:
    return _package(module, MODULES[module].name == "__init__.py")


def _package_graph() -> dict[str, set[str]]:
    graph: dict[str, set[str]] = {}
    for module, imported in GRAPH.items():
        src = _package_of(module)
        deps = graph.setdefault(src, set())
        deps.update(d for d in (_package_of(i) for i in imported) if d != src)
    return graph


def _cycle(graph: dict[str, set[str]]) -> list[str] | None:
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(node: str) -> list[str] | None:
        state[node] = 1
        stack.append(node)
        for nxt in sorted(graph.get(node, ())):
            if state.get(nxt) == 1:
                return stack[stack.index(nxt) :] + [nxt]
            if nxt not in state and (found := visit(nxt)):
                return found
        stack.pop()
        state[node] = 2
        return None

    for node in sorted(graph):
        if node not in state and (found := visit(node)):
            return found
    return None


def test_no_import_loop_between_packages() -> None:
    assert _cycle(_package_graph()) is None, " -> ".join(_cycle(_package_graph()) or [])


@pytest.mark.parametrize(
    ("importer", "forbidden"),
    [
        ("rlrws", ("hil", "rsu_sim", "obu_sim")),  # the warner never knows the rig
        ("rsu_sim", ("rlrws.app", "obu_sim", "hil")),
        ("obu_sim", ("rlrws.app", "rsu_sim", "hil")),
        ("rlrws.common", ("rlrws.",)),  # the bottom imports nothing of the project's own
        ("rlrws.bus", ("rlrws.app", "rlrws.core", "rlrws.mpc", "rlrws.prediction")),
    ],
)
def test_layers(importer: str, forbidden: tuple[str, ...]) -> None:
    bad = sorted(
        f"{m} imports {i}"
        for m, imported in GRAPH.items()
        if m == importer or m.startswith(importer + ".")
        for i in imported
        if any(i == f.rstrip(".") or i.startswith(f.rstrip(".") + ".") for f in forbidden)
        and not (importer == "rlrws.common" and i.startswith("rlrws.common"))
    )
    assert not bad, bad
