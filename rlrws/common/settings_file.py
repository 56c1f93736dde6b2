"""What every settings model read from a file shares: paths relative to that file, and numbers
that are numbers (`StrictNumbers`).

Below the bus, the V2X security and the simulators, which all name files in their settings;
the loader that passes the file's folder (`rlrws.bus.config.load_settings_file`) sets
`SETTINGS_DIR` in the validation context.
"""

from __future__ import annotations

from pathlib import Path
from types import UnionType
from typing import Annotated, Any, Union, get_args, get_origin

from pydantic import AfterValidator, BaseModel, ValidationInfo, field_validator

SETTINGS_DIR = "settings_dir"
"""Validation context key: the folder of the settings file being read (`load_settings_file`)."""


def _from_settings_dir(path: Path, info: ValidationInfo) -> Path:
    base = (info.context or {}).get(SETTINGS_DIR)
    if base is None or path.is_absolute():
        return path
    return Path(base) / path


SettingsPath = Annotated[Path, AfterValidator(_from_settings_dir)]
"""A file named in a settings file. A relative path is relative to the folder of the settings
file, as in most configuration formats, so `rsu-sim --config runs/a/rsu.toml` with
`geometry_file = "geometry.json"` reads runs/a/geometry.json wherever it is started from.
Settings built in Python (no file) keep the path as given."""


def _numeric(annotation: Any) -> bool:
    """Whether a field's type takes numbers only (int, float, bool; optional or constrained)."""
    if get_origin(annotation) is Annotated:
        return _numeric(get_args(annotation)[0])
    if get_origin(annotation) in (Union, UnionType):
        members = [a for a in get_args(annotation) if a is not type(None)]
        return bool(members) and all(_numeric(a) for a in members)
    return isinstance(annotation, type) and issubclass(annotation, (int, float))


def _numeric_items(annotation: Any) -> bool:
    """Whether a field's type is a tuple or list of numbers (`tuple[float, ...]`)."""
    if get_origin(annotation) is Annotated:
        return _numeric_items(get_args(annotation)[0])
    if get_origin(annotation) in (Union, UnionType):
        return any(_numeric_items(a) for a in get_args(annotation))
    args = [a for a in get_args(annotation) if a is not Ellipsis]
    return get_origin(annotation) in (tuple, list) and bool(args) and all(map(_numeric, args))


class StrictNumbers(BaseModel):
    """A model whose numbers must be numbers: pydantic would read `limit = "1.25"` as 1.25,
    so a quoted number in a file (a typo, or a value meant as something else) went unnoticed.
    Every field that takes numbers refuses a string, naming it; everything else (paths, times,
    names) is read as before. The models of settings, scenarios, plans and campaigns derive
    from it."""

    @field_validator("*", mode="before")
    @classmethod
    def _no_strings_for_numbers(cls, value: Any, info: ValidationInfo) -> Any:
        field = cls.model_fields.get(info.field_name or "")
        if field is None:
            return value
        if isinstance(value, str) and _numeric(field.annotation):
            raise ValueError(f"a number, not the string {value!r}")
        if isinstance(value, list | tuple) and _numeric_items(field.annotation):
            for item in value:
                if isinstance(item, str):
                    raise ValueError(f"numbers, not the string {item!r}")
        return value
