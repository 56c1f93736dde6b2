"""The warner registry: names from the entry-point group, clear errors, third-party warners,
each warner's table validated by its own settings model."""

from __future__ import annotations

import sys
from importlib.metadata import entry_points
from pathlib import Path

import pytest
from pydantic import ValidationError

from rlrws.baseline.settings import BaselineWarnerSettings
from rlrws.common.types import Phase, PhaseEvent, SignalTiming, VehicleState, WarningStatus
from rlrws.core import registry
from rlrws.core.protocol import WarnerPlugin
from rlrws.core.registry import UnknownWarnerError, warner_names, warner_plugin, warner_settings
from rlrws.core.settings import WarnerSettings
from rlrws.proposed.settings import ProposedSettings

PLUGINS = Path(__file__).resolve().parents[2] / "plugins"
"""A folder with an installed-looking distribution (`tiny_warner`) and its entry points."""


@pytest.fixture
def tiny_on_path(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.syspath_prepend(str(PLUGINS))
    monkeypatch.delitem(sys.modules, "tiny_warner", raising=False)


def test_unknown_names_are_named_with_the_registered_ones() -> None:
    with pytest.raises(UnknownWarnerError, match=r"unknown warner 'magic' \(registered: .*rlrws"):
        warner_plugin("magic")
    with pytest.raises(UnknownWarnerError, match="unknown warner 'rlrw'; did you mean 'rlrws'"):
        warner_plugin("rlrw")
    with pytest.raises(UnknownWarnerError, match="unknown warner 'magic'"):
        warner_settings({"algorithm": "magic"})


def test_an_entry_point_that_is_no_plugin_is_refused(tiny_on_path: None) -> None:
    with pytest.raises(UnknownWarnerError, match="not a WarnerPlugin"):
        warner_plugin("tiny-broken")


def test_a_third_party_warner_is_one_module_and_one_entry_point(tiny_on_path: None) -> None:
    assert "tiny" in warner_names()
    plugin = warner_plugin("tiny")
    settings = warner_settings({"algorithm": "tiny", "stop_margin_m": 3.0})
    assert type(settings) is plugin.settings and settings.stop_margin_m == 3.0
    assert plugin.settings().algorithm == "tiny"  # its model alone names the warner
    core = plugin.build(settings)
    core.observe_signal(SignalTiming(0.0, (PhaseEvent(Phase.RED, likely_end_s=30.0),)))
    core.observe_ego(VehicleState(0.0, -100.0, 20.0))
    out = core.warn(0.0)
    assert out.algorithm == "tiny" and out.status is WarningStatus.OK
    assert out.value == pytest.approx(20.0 * 20.0**2 / (2.0 * 97.0))  # u = 20 a, 3 m short


def test_the_entry_points_are_read_once_for_one_path(monkeypatch: pytest.MonkeyPatch) -> None:
    reads: list[str] = []

    def counted(group: str) -> object:
        reads.append(group)
        return entry_points(group=group)

    monkeypatch.setattr(registry, "entry_points", counted)
    monkeypatch.setattr(registry, "_READ", {})  # nothing read yet
    warner_plugin("rlrws")
    monkeypatch.syspath_prepend(str(PLUGINS))  # a new path: read again, once
    monkeypatch.delitem(sys.modules, "tiny_warner", raising=False)
    warner_plugin("rlrws")
    warner_settings({"algorithm": "tiny"})
    assert "tiny" in warner_names()
    assert reads == [registry.GROUP] * 2


def test_each_warner_gets_its_own_settings_model() -> None:
    assert type(warner_settings()) is ProposedSettings  # no algorithm: the proposed warner
    assert type(warner_settings({"algorithm": "rlrws"})) is ProposedSettings
    baseline = warner_settings({"algorithm": "baseline", "baseline": {"decel_mps2": 2.5}})
    assert isinstance(baseline, BaselineWarnerSettings) and baseline.baseline.decel_mps2 == 2.5
    assert warner_plugin("rlrws").settings is ProposedSettings
    assert warner_plugin("baseline").settings is BaselineWarnerSettings
    assert not {"mpc", "traffic", "predictor"} & set(BaselineWarnerSettings.model_fields)
    assert "baseline" not in ProposedSettings.model_fields


@pytest.mark.parametrize(
    ("table", "key"),
    [
        ({"algorithm": "baseline", "mpc": {"ref_decel_mps2": 1.0}}, "mpc"),  # the proposed's
        ({"algorithm": "rlrws", "baseline": {"decel_mps2": 2.0}}, "baseline"),  # the baseline's
        ({"algorithm": "rlrws", "mpc": {"ref_decl_mps2": 1.0}}, "mpc.ref_decl_mps2"),
        ({"algo": "rlrws"}, "algo"),
    ],
)
def test_a_key_the_warners_model_does_not_know_is_named(table: dict, key: str) -> None:
    with pytest.raises(ValidationError) as err:
        warner_settings(table)
    locs = [".".join(map(str, e["loc"])) for e in err.value.errors()]
    assert locs == [key] and err.value.errors()[0]["type"] == "extra_forbidden"


def test_settings_already_built_must_be_the_warners_own() -> None:
    own = BaselineWarnerSettings()
    assert warner_settings(own) is own and own.algorithm == "baseline"
    with pytest.raises(ValueError, match="not warner 'baseline'"):
        warner_settings(WarnerSettings(algorithm="baseline"))


def test_a_written_table_names_its_warner() -> None:
    """Settings dumped as a table always carry `algorithm`, so the same warner reads them back."""
    table = BaselineWarnerSettings(baseline={"decel_mps2": 2.0}).model_dump(exclude_unset=True)
    assert table == {"algorithm": "baseline", "baseline": {"decel_mps2": 2.0}}
    assert warner_settings(table) == BaselineWarnerSettings(baseline={"decel_mps2": 2.0})


def test_a_plugin_without_a_settings_model_gets_the_shared_keys() -> None:
    bare = WarnerPlugin(name="bare", graded=True, summary="", build=lambda s: s)
    assert bare.settings is WarnerSettings
