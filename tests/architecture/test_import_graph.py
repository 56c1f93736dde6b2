"""The import graph of the project's own code: no loop of modules or of packages, every import
read (function-level ones included), the layers of docs/architecture.md (the warner below the
rig, the simulators beside it, `rlrws.common` at the bottom) and the rooms of `hil` in the
order its package docstring gives."""

from __future__ import annotations

import ast
import functools
from collections.abc import Iterator
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
TOP_LEVEL = ("rlrws", "rsu_sim", "obu_sim", "hil")

HIL_ROOMS: tuple[tuple[str, ...], ...] = (
    ("world",),
    ("faults",),
    ("scenarios",),
    ("sim",),
    ("judge",),
    ("suite",),
    ("writeup",),
    ("run",),
    ("recordings",),
    ("acceptance", "campaign", "display"),
    ("cli",),
)
"""`hil`'s rooms, lowest first; a room imports only rooms of an earlier entry (rooms of one
entry are peers and import neither of each other)."""


def _modules() -> Iterator[tuple[str, Path]]:
    for top in TOP_LEVEL:
        for path in sorted((ROOT / top).rglob("*.py")):
            parts = path.relative_to(ROOT).with_suffix("").parts
            if parts[-1] == "__init__":
                parts = parts[:-1]
            yield ".".join(parts), path


MODULES = dict(_modules())


def _package(module: str) -> str:
    return module if MODULES[module].name == "__init__.py" else module.rpartition(".")[0]


def _resolve(name: str) -> str | None:
    """The project module an imported name lives in: the name itself, or the module it is an
    attribute of (`from hil.run import rig` is `hil.run.rig`; `from hil.run.rig import X` is
    `hil.run.rig`)."""
    while name:
        if name in MODULES:
            return name
        name = name.rpartition(".")[0]
    return None


def _imports(module: str, path: Path) -> set[str]:
    """The project's modules that `module` imports, at any depth of its code."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    package = _package(module)
    found: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                head = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join([*head, base] if base else head)
            # `from pkg import sub` imports the submodule; `from pkg import name`, what pkg's
            # __init__ defines or re-exports
            names = [
                f"{base}.{alias.name}" if f"{base}.{alias.name}" in MODULES else base
                for alias in node.names
            ]
        else:
            continue
        found.update(m for m in map(_resolve, names) if m is not None and m != module)
    return found


@functools.cache
def module_graph() -> dict[str, set[str]]:
    """Each module's imports of the project's modules; parsed on first use, not at collection
    (every test worker collects this file, one runs its tests)."""
    return {m: _imports(m, p) for m, p in MODULES.items()}


def _package_graph() -> dict[str, set[str]]:
    graph: dict[str, set[str]] = {}
    for module, imported in module_graph().items():
        src = _package(module)
        deps = graph.setdefault(src, set())
        # a package's own __init__ importing its submodules is not a loop
        deps.update(d for d in map(_package, imported) if d != src and not d.startswith(src + "."))
    return graph


def _component(module: str) -> str:
    """The package under the top level a module belongs to, with its sub-packages
    (`rlrws.dot2.settings` is `rlrws.dot2`; `rsu_sim.faults` is `rsu_sim`)."""
    parts = module.split(".")
    return ".".join(parts[:2]) if parts[0] in ("rlrws", "hil") else parts[0]


def _component_graph() -> dict[str, set[str]]:
    graph: dict[str, set[str]] = {}
    for module, imported in module_graph().items():
        src = _component(module)
        graph.setdefault(src, set()).update(d for d in map(_component, imported) if d != src)
    # the top level's own __init__ (`rlrws`, `hil`) is the top package, not a layer under it
    return {k: {d for d in v if d not in TOP_LEVEL} for k, v in graph.items() if k not in TOP_LEVEL}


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


def test_function_level_imports_are_read() -> None:
    """The graph sees an import inside a function (`hil.campaign.forkserver` imports the
    zygote only in the fork server's main)."""
    assert "hil.run.zygote" in module_graph()["hil.campaign.forkserver"]


def test_no_import_loop_between_modules() -> None:
    found = _cycle(module_graph())
    assert found is None, " -> ".join(found or [])


def test_no_import_loop_between_packages() -> None:
    found = _cycle(_package_graph())
    assert found is None, " -> ".join(found or [])


def test_no_import_loop_between_components() -> None:
    """No loop of packages counted with their sub-packages (`rlrws.bus` -> `rlrws.j2735` ->
    `rlrws.dot2` -> `rlrws.bus` is one, though `rlrws.dot2.settings` is a package of its
    own)."""
    found = _cycle(_component_graph())
    assert found is None, " -> ".join(found or [])


def _room(module: str) -> str | None:
    parts = module.split(".")
    return parts[1] if parts[0] == "hil" and len(parts) > 1 else None


def test_every_hil_module_is_in_a_room() -> None:
    rooms = {r for entry in HIL_ROOMS for r in entry}
    loose = sorted(m for m in MODULES if m.startswith("hil.") and _room(m) not in rooms)
    assert not loose, loose


def test_hil_rooms_import_only_the_rooms_below() -> None:
    rank = {room: i for i, entry in enumerate(HIL_ROOMS) for room in entry}
    bad = sorted(
        f"{m} imports {i}"
        for m, imported in module_graph().items()
        if (src := _room(m)) in rank
        for i in imported
        if (dst := _room(i)) in rank and dst != src and rank[dst] >= rank[src]
    )
    assert not bad, bad


@pytest.mark.parametrize(
    ("importer", "forbidden"),
    [
        ("rlrws", ("hil", "rsu_sim", "obu_sim")),  # the warner never knows the rig
        ("rsu_sim", ("rlrws.app", "obu_sim", "hil")),
        ("obu_sim", ("rlrws.app", "rsu_sim", "hil")),
        ("rlrws.common", ("rlrws.",)),  # the bottom imports nothing of the project's own
        ("rlrws.bus", ("rlrws.app", "rlrws.core", "rlrws.mpc", "rlrws.prediction")),
        # the seam knows no warner: each brings its settings model and core in its plugin
        (
            "rlrws.core",
            ("rlrws.proposed", "rlrws.baseline", "rlrws.mpc", "rlrws.prediction", "rlrws.app"),
        ),
        ("rlrws.proposed", ("rlrws.baseline", "rlrws.app")),
        ("rlrws.baseline", ("rlrws.proposed", "rlrws.mpc", "rlrws.prediction", "rlrws.app")),
    ],
)
def test_layers(importer: str, forbidden: tuple[str, ...]) -> None:
    bad = sorted(
        f"{m} imports {i}"
        for m, imported in module_graph().items()
        if m == importer or m.startswith(importer + ".")
        for i in imported
        if any(i == f.rstrip(".") or i.startswith(f.rstrip(".") + ".") for f in forbidden)
        and not (importer == "rlrws.common" and i.startswith("rlrws.common"))
    )
    assert not bad, bad


def _reached(importer: str) -> set[str]:
    """Every module of the project that `importer` (a module or a package with its modules)
    imports, directly or through others."""
    graph = module_graph()
    todo = [m for m in graph if m == importer or m.startswith(importer + ".")]
    seen = set(todo)
    while todo:
        for nxt in graph[todo.pop()]:
            if nxt not in seen:
                seen.add(nxt)
                todo.append(nxt)
    return seen


@pytest.mark.parametrize("importer", ["hil.scenarios", "hil.faults", "rlrws.messages.faults"])
def test_the_scenario_schema_imports_no_simulator(importer: str) -> None:
    """The scenario model validates `[[faults]]` through the registry of kinds
    (`rlrws.messages.faults.KINDS`, fed by entry points), not through the simulators: neither
    it nor what it imports, at any depth, imports `rsu_sim` or `obu_sim`."""
    bad = sorted(m for m in _reached(importer) if m.split(".")[0] in ("rsu_sim", "obu_sim"))
    assert not bad, bad


def _report() -> str:
    """Every loop and room violation at once, for `python tests/architecture/...`."""
    return "\n".join(
        [
            f"module loop: {_cycle(module_graph())}",
            f"package loop: {_cycle(_package_graph())}",
            f"component loop: {_cycle(_component_graph())}",
        ]
    )


if __name__ == "__main__":
    print(_report())
