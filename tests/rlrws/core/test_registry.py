"""The warner registry: names from the entry-point group, clear errors, third-party warners."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

from rlrws.common.types import Phase, PhaseEvent, SignalTiming, VehicleState, WarningStatus
from rlrws.core.registry import UnknownWarnerError, warner_names, warner_plugin
from rlrws.core.settings import WarnerSettings

PLUGINS = Path(__file__).resolve().parents[2] / "plugins"
"""A folder with an installed-looking distribution (`tiny_warner`) and its entry points."""


@pytest.fixture
def tiny_on_path(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.syspath_prepend(str(PLUGINS))
    monkeypatch.delitem(sys.modules, "tiny_warner", raising=False)


def test_unknown_names_are_named_with_the_registered_ones() -> None:
    with pytest.raises(UnknownWarnerError, match=r"unknown warner 'magic'; registered: .*rlrws"):
        warner_plugin("magic")
    with pytest.raises(ValueError, match="unknown warner 'magic'"):
        WarnerSettings(algorithm="magic")


def test_an_entry_point_that_is_no_plugin_is_refused(tiny_on_path: None) -> None:
    with pytest.raises(UnknownWarnerError, match="not a WarnerPlugin"):
        warner_plugin("tiny-broken")


def test_a_third_party_warner_is_one_module_and_one_entry_point(tiny_on_path: None) -> None:
    assert "tiny" in warner_names()
    plugin = warner_plugin("tiny")
    core = plugin.build(WarnerSettings(algorithm="tiny"))
    core.observe_signal(SignalTiming(0.0, (PhaseEvent(Phase.RED, likely_end_s=30.0),)))
    core.observe_ego(VehicleState(0.0, -100.0, 20.0))
    out = core.warn(0.0)
    assert out.algorithm == "tiny" and out.status is WarningStatus.OK
    assert out.value == pytest.approx(20.0 * 20.0**2 / (2.0 * 97.0))  # u = 20 a, 3 m short
