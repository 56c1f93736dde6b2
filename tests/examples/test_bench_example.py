"""The bench example (examples/bench): the simulators' example configs read, with the shipped
geometry, which is the rig's current intersection."""

from __future__ import annotations

import json
from pathlib import Path

from hil.world.geometry import load_geometry
from hil.world.network import build_network
from obu_sim.main import rsu_position
from obu_sim.settings import ObuSettings
from rlrws.bus.config import load_settings_file
from rlrws.messages.geometry import load_geometry_file
from rsu_sim.settings import RsuSettings

ROOT = Path(__file__).resolve().parents[2]
SHIPPED = ROOT / "examples" / "bench" / "geometry.json"


def test_the_shipped_geometry_is_the_rigs_intersection() -> None:
    """All of it but the network's folder, which is the build cache of the machine."""
    current = load_geometry(build_network()).to_json_dict()
    current["net_file"] = Path(str(current["net_file"])).name
    assert json.loads(SHIPPED.read_text(encoding="utf-8")) == current, (
        "examples/bench/geometry.json is stale: write `python -m hil.world geometry` there "
        "with net_file as the file's name alone"
    )


def test_the_rsu_example_config_reads_with_its_geometry() -> None:
    settings = load_settings_file(RsuSettings, ROOT / "rsu_sim" / "example.toml")
    assert settings.geometry_file.resolve() == SHIPPED
    assert load_geometry_file(settings.geometry_file).ingress


def test_the_obu_example_config_finds_the_rsu_in_its_geometry() -> None:
    settings = load_settings_file(ObuSettings, ROOT / "obu_sim" / "example.toml")
    lat_deg, lon_deg = rsu_position(settings)
    assert 44.0 < lat_deg < 45.5 and -94.0 < lon_deg < -93.0  # Minnesota, the paper's site
