"""The warners that can be named: the entry-point group `rlrws.warners`.

A package adds a warner with one module (a `WarnerPlugin`, the settings model it declares
and the core it builds) and one entry point, e.g. in its `pyproject.toml`:

    [project.entry-points."rlrws.warners"]
    tiny = "tiny_warner:PLUGIN"

Every place that names warners (settings validation, the warm-up, scenarios, the rig's CLI,
the model in the loop, the suite) reads them from here, and every place that reads a
warner's settings validates them with `warner_settings`: by the model of the warner the
table names, and by no other.
"""

from __future__ import annotations

import sys
from collections.abc import Mapping
from importlib.metadata import EntryPoint, entry_points
from typing import Any

from rlrws.common.input_errors import did_you_mean
from rlrws.core.protocol import WarnerPlugin
from rlrws.core.settings import DEFAULT_WARNER, WarnerSettings

GROUP = "rlrws.warners"


class UnknownWarnerError(ValueError):
    """No warner of that name is registered, or its entry point is not a `WarnerPlugin`."""


_READ: dict[tuple[str, ...], dict[str, EntryPoint]] = {}
"""The group's entry points as read for one `sys.path` (the last one only)."""


def _entry_points() -> dict[str, EntryPoint]:
    """The group's entry points by name, read again only when `sys.path` changed (a test's
    plugin folder put on it): reading them scans every installed distribution's metadata,
    about 10 ms, and a warner process names its warner three times as it starts (a fork of a
    warmed process, `hil.run.zygote`, has them read already)."""
    path = tuple(sys.path)
    found = _READ.get(path)
    if found is None:
        _READ.clear()
        found = _READ[path] = {ep.name: ep for ep in entry_points(group=GROUP)}
    return found


def warner_names() -> tuple[str, ...]:
    """The registered warners' names, sorted."""
    return tuple(sorted(_entry_points()))


def warner_plugin(name: str) -> WarnerPlugin[Any]:
    """The plugin registered as `name`; UnknownWarnerError naming the known ones otherwise."""
    registered = _entry_points()
    if name not in registered:
        known = ", ".join(sorted(registered)) or "none"
        hint = did_you_mean(name, registered)
        raise UnknownWarnerError(f"unknown warner {name!r}{hint} (registered: {known})")
    plugin = registered[name].load()
    if not isinstance(plugin, WarnerPlugin) or plugin.name != name:
        raise UnknownWarnerError(
            f"entry point {name!r} of {GROUP} ({registered[name].value}) is not a WarnerPlugin "
            f"named {name!r}"
        )
    if not (isinstance(plugin.settings, type) and issubclass(plugin.settings, WarnerSettings)):
        raise UnknownWarnerError(
            f"warner {name!r} ({registered[name].value}): its settings model "
            f"{plugin.settings!r} is not a rlrws.core.settings.WarnerSettings"
        )
    return plugin


def warner_settings(
    table: Mapping[str, Any] | WarnerSettings | None = None,
    context: Mapping[str, Any] | None = None,
) -> WarnerSettings:
    """A warner's settings from its `[warner]` table: validated by the settings model of the
    warner its `algorithm` names (`DEFAULT_WARNER` when it names none), so a key that warner
    does not declare is a pydantic ValidationError naming the key; UnknownWarnerError for a
    warner that is not registered. Settings already built are returned if they are that
    warner's model's. `context`: pydantic's validation context (a settings file's folder)."""
    if isinstance(table, WarnerSettings):
        plugin = warner_plugin(table.algorithm)
        if not isinstance(table, plugin.settings):
            raise ValueError(
                f"settings of type {type(table).__name__} are not warner {plugin.name!r}'s "
                f"({plugin.settings.__name__})"
            )
        return table
    table = dict(table or {})
    name = table.get("algorithm", DEFAULT_WARNER)
    if not isinstance(name, str):
        raise ValueError(f"algorithm must be a warner's name, got {name!r}")
    plugin = warner_plugin(name)
    settings = plugin.settings.model_validate(table, context=context)
    if settings.algorithm != name:
        raise ValueError(
            f"warner {name!r}'s settings model {plugin.settings.__name__} says algorithm "
            f"{settings.algorithm!r}: its default must be the warner's name"
        )
    return settings
