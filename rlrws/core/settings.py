"""What every warner's settings have: the base of a warner plugin's own settings model.

The `[warner]` table of the warner's config (and a scenario's `warner_settings`) is validated
by the model of the warner its `algorithm` names (`WarnerPlugin.settings`, looked up by
`rlrws.core.registry.warner_settings`): this base's keys (the algorithm, the display's colour
bands, which `rlrws.core.gate` reads) and the warner's own. A key that model does not know is
an error naming the key, so no warner reads another's settings and none has to be added here.

A plugin's model is light to import: the warner process reads and validates its settings
without importing its core (for the proposed warner the traffic prediction's filter stack,
about half a second of CPU at start-up); `rlrws.app.warmup` loads the core in the background.
"""

from __future__ import annotations

from pydantic import ConfigDict, Field, model_validator

from rlrws.common.params import ColorBands
from rlrws.common.settings_file import StrictNumbers

DEFAULT_WARNER = "rlrws"
"""The warner a `[warner]` table without `algorithm` configures: the proposed warner."""


class WarnerSettings(StrictNumbers):
    """The keys every warner's table has; a plugin's own model subclasses it, adds its fields
    and sets `algorithm`'s default to its registered name (the model alone then builds a
    working core). Validated once at the edge."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    algorithm: str = Field(
        DEFAULT_WARNER,
        description="the registered warner to run (entry-point group rlrws.warners)",
    )
    colors: ColorBands = ColorBands()

    @model_validator(mode="after")
    def _names_its_algorithm(self) -> WarnerSettings:
        # counted as set: a table written from these settings always says which warner's it
        # is, so it is read back by the same warner's model
        self.model_fields_set.add("algorithm")
        return self
