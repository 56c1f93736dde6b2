"""Scenarios as validated TOML files: the model, the loader and the built-in set."""

from hil.scenarios.loader import BUILTIN_SCENARIOS, ScenarioError, load_scenario
from hil.scenarios.model import Scenario

__all__ = ["BUILTIN_SCENARIOS", "Scenario", "ScenarioError", "load_scenario"]
