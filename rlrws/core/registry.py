"""The warners that can be named: the entry-point group `rlrws.warners`.

A package adds a warner with one module (a `WarnerPlugin` and the core it builds) and one
entry point, e.g. in its `pyproject.toml`:

    [project.entry-points."rlrws.warners"]
    tiny = "tiny_warner:PLUGIN"

Every place that names warners (settings validation, the warm-up, scenarios, the rig's CLI,
the model in the loop, the suite) reads them from here.
"""

from __future__ import annotations

from importlib.metadata import EntryPoint, entry_points

from rlrws.core.protocol import WarnerPlugin

GROUP = "rlrws.warners"


class UnknownWarnerError(ValueError):
    """No warner of that name is registered, or its entry point is not a `WarnerPlugin`."""


def _entry_points() -> dict[str, EntryPoint]:
    return {ep.name: ep for ep in entry_points(group=GROUP)}


def warner_names() -> tuple[str, ...]:
    """The registered warners' names, sorted."""
    return tuple(sorted(_entry_points()))


def warner_plugin(name: str) -> WarnerPlugin:
    """The plugin registered as `name`; UnknownWarnerError naming the known ones otherwise."""
    registered = _entry_points()
    if name not in registered:
        known = ", ".join(sorted(registered)) or "none"
        raise UnknownWarnerError(f"unknown warner {name!r}; registered: {known}")
    plugin = registered[name].load()
    if not isinstance(plugin, WarnerPlugin) or plugin.name != name:
        raise UnknownWarnerError(
            f"entry point {name!r} of {GROUP} ({registered[name].value}) is not a WarnerPlugin "
            f"named {name!r}"
        )
    return plugin
