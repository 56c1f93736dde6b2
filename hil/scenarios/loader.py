"""Load a scenario by built-in name or file path, with errors that say what is wrong."""

from __future__ import annotations

import tomllib
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from pydantic import ValidationError

from hil.scenarios.driver_params import validate_driver_params
from hil.scenarios.model import DriverSpec, Scenario
from rlrws.common.input_errors import did_you_mean, validation_message
from rlrws.common.toml_text import loads_toml

BUILTIN_DIR = Path(__file__).resolve().parent / "builtin"


class ScenarioError(ValueError):
    """A scenario could not be found or is invalid; the message names the file and the key."""


def builtin_names(folder: Path = BUILTIN_DIR) -> tuple[str, ...]:
    """The scenarios of `folder`, one per `<name>.toml`: by their `builtin_order`, those
    without one after the others, ties by name."""
    keys = []
    for path in folder.glob("*.toml"):
        try:
            order = loads_toml(path.read_text(encoding="utf-8")).get("builtin_order")
        except (tomllib.TOMLDecodeError, UnicodeDecodeError) as err:
            raise ScenarioError(f"scenario file {path} is not valid TOML: {err}") from None
        if order is not None and (not isinstance(order, int) or isinstance(order, bool)):
            raise ScenarioError(f"invalid scenario {path}: builtin_order: {order!r} is not an int")
        keys.append((order is None, order or 0, path.stem))
    return tuple(stem for *_, stem in sorted(keys))


BUILTIN_SCENARIOS: tuple[str, ...] = builtin_names()
"""Every file of `builtin/`, in its `builtin_order`: the paper's six simulations (Sections 5.3,
5.4, 10-60) and its three road tests (Section 6, 70-90), then two that test "only when
necessary": a green pass with time to spare and a yellow that begins in the dilemma zone
(100, 110); single-red with a second RSU in radio range (120); and traffic as flows with a
connected share (`[[flows]]`, 130). A new built-in is one file there."""


def scenario_from_dict(data: dict[str, object], source: str) -> Scenario:
    """Validate parsed TOML; `source` names it in errors."""
    try:
        scenario = Scenario.model_validate(data)
    except ValidationError as err:
        raise ScenarioError(
            f"invalid scenario {source}: {validation_message(err, data, Scenario)}"
        ) from None

    try:
        validate_driver_params(scenario.driver.name, scenario.driver.params)
    except ValueError as err:
        raise ScenarioError(f"invalid scenario {source}: driver.params: {err}") from None
    return scenario


def load_scenario(name_or_path: str | Path) -> Scenario:
    """A built-in scenario by name (see BUILTIN_SCENARIOS) or a TOML file by path."""
    text = str(name_or_path)
    path = Path(text)
    if text in BUILTIN_SCENARIOS:
        path = BUILTIN_DIR / f"{text}.toml"
    elif not (path.suffix == ".toml" or path.exists()):
        raise ScenarioError(
            f"unknown scenario {text!r}{did_you_mean(text, BUILTIN_SCENARIOS)} (not a built-in "
            f"name: {', '.join(BUILTIN_SCENARIOS)}; and not a .toml file)"
        )
    if not path.is_file():
        raise ScenarioError(f"scenario file not found: {path}")
    try:
        data = loads_toml(path.read_text(encoding="utf-8"))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as err:
        raise ScenarioError(f"scenario file {path} is not valid TOML: {err}") from None
    return scenario_from_dict(data, str(path))


def with_driver(base: Scenario, driver: DriverSpec, source: str) -> Scenario:
    """`base` with `driver` (name and params) instead of its own; ScenarioError naming
    `source` if the driver's params do not validate."""
    data = base.model_dump(exclude_unset=True, mode="json")
    data["driver"] = driver.model_dump(mode="json")
    return scenario_from_dict(data, source)


def driver_label(driver: DriverSpec) -> str:
    """A driver in a file name: its name and its params' values, `human-attentive-1.5`."""
    return "-".join([driver.name, *(str(driver.params[k]) for k in sorted(driver.params))])


def with_fault(base: Scenario, table: Mapping[str, Any], source: str) -> Scenario:
    """`base` with one more `[[faults]]` table, after its own (its outcome is the last entry
    of the run's `faults`); ScenarioError naming `source` if the table does not validate."""
    data = base.model_dump(exclude_unset=True, mode="json")
    data["faults"] = [*data.get("faults", []), dict(table)]
    return scenario_from_dict(data, source)
