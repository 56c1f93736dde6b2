"""The warner process's settings: its `[warner]` table is the core's, validated by the settings
model of the warner its `algorithm` names, and written back as it was given."""

from __future__ import annotations

from pathlib import Path

import pytest
from pydantic import ValidationError

from rlrws.app.settings import WarnerAppSettings
from rlrws.baseline.settings import BaselineWarnerSettings
from rlrws.bus.config import load_settings_file
from rlrws.proposed.settings import ProposedSettings

EXAMPLE = Path(__file__).resolve().parents[3] / "rlrws" / "app" / "example.toml"
NODE = {"name": "rlrws-warner"}


def test_the_example_config_reads() -> None:
    settings = load_settings_file(WarnerAppSettings, EXAMPLE)
    assert type(settings.warner) is ProposedSettings and settings.warner.algorithm == "rlrws"


def test_each_algorithm_gets_its_own_model() -> None:
    default = WarnerAppSettings.model_validate({"node": NODE})
    assert type(default.warner) is ProposedSettings
    baseline = WarnerAppSettings.model_validate(
        {"node": NODE, "warner": {"algorithm": "baseline", "baseline": {"decel_mps2": 2.0}}}
    )
    assert isinstance(baseline.warner, BaselineWarnerSettings)
    assert baseline.warner.baseline.decel_mps2 == 2.0
    built = WarnerAppSettings(node=NODE, warner=BaselineWarnerSettings())
    assert type(built.warner) is BaselineWarnerSettings


@pytest.mark.parametrize(
    ("warner", "loc"),
    [
        ({"algorithm": "baseline", "mpc": {"ref_decel_mps2": 1.0}}, "warner.mpc"),
        ({"algorithm": "rlrws", "baseline": {}}, "warner.baseline"),
        ({"mpc": {"ref_decl_mps2": 1.0}}, "warner.mpc.ref_decl_mps2"),
    ],
)
def test_a_key_of_another_warner_is_refused_naming_it(warner: dict, loc: str) -> None:
    with pytest.raises(ValidationError) as err:
        WarnerAppSettings.model_validate({"node": NODE, "warner": warner})
    assert [".".join(map(str, e["loc"])) for e in err.value.errors()] == [loc]


def test_an_unknown_algorithm_is_named() -> None:
    with pytest.raises(ValidationError, match=r"unknown warner 'magic' \(registered: .*baseline"):
        WarnerAppSettings.model_validate({"node": NODE, "warner": {"algorithm": "magic"}})


def test_the_warner_table_is_written_back_as_given() -> None:
    """What the rig writes into a run's config (and hashes for an acceptance report): the
    table as set, the warner's own keys included, nothing added but the algorithm."""
    table = {"algorithm": "rlrws", "mpc": {"ref_decel_mps2": 1.0, "weights": {"jerk": 0.005}}}
    settings = WarnerAppSettings.model_validate({"node": NODE, "warner": table})
    assert settings.model_dump(exclude_unset=True)["warner"] == table
    bare = WarnerAppSettings.model_validate({"node": NODE, "warner": {"colors": {}}})
    assert bare.model_dump(exclude_unset=True)["warner"] == {"algorithm": "rlrws", "colors": {}}
