"""A run's launch plan: what the rig derives from the participant table before it starts
anything.

`run_table` is the table of one run (`hil.run.participants.PARTICIPANTS`, less the recorder
when nothing is recorded, plus the scenario's extra RSUs, the shadow warners and a command
DUT in the warner's place). `plan_launch` validates every process's settings, writes each to
`config/<name>.toml` and derives the command lines, the launch order, the lockstep order, the
observers and the process under test; `write_world_files` puts the geometry files and a signed
run's PKI beside the configs.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import tomli_w
from pydantic import BaseModel

from hil.run.display_process import display
from hil.run.dut_command import with_command_warner
from hil.run.participants import (
    GEOMETRY_FILE,
    PARTICIPANTS,
    Participant,
    RunContext,
    build_settings,
    extra_rsu,
    geometry_file,
    lockstep_order,
    observers,
    settings_toml,
    shadow,
    subject_of,
    write_pki,
)
from hil.run.processes import WarmStart, entry_point
from hil.scenarios.model import DriverSpec, Scenario, check_seed
from hil.scenarios.warners import NO_WARNER
from hil.world.geometry import moved_geometry
from rlrws.messages.geometry import WorldGeometry

RECORDER = "recorder"
"""The participant `run_scenario(..., record=False)` leaves out."""


def effective_scenario(
    scenario: Scenario, *, warner: str, driver: str | None, seed: int | None
) -> Scenario:
    """The scenario with the run's overrides applied (driver params kept if the name stays)."""
    update: dict[str, Any] = {"warner": warner if warner != NO_WARNER else scenario.warner}
    if driver is not None and driver != scenario.driver.name:
        update["driver"] = DriverSpec(name=driver)
    if seed is not None:
        update["seed"] = check_seed(seed)
    return scenario.model_copy(update=update)


def run_table(
    scenario: Scenario,
    *,
    record: bool,
    shadows: Sequence[str],
    warner_cmd: str | None,
    display_port: int | None = None,
) -> tuple[Participant, ...]:
    """The processes of one run: the table, less the recorder without `record`, plus the
    scenario's extra RSUs, the shadow warners and, with a `display_port`, the browser display
    (`hil.run.display_process`); `warner_cmd` runs in the warner's place."""
    kept = PARTICIPANTS if record else tuple(p for p in PARTICIPANTS if p.name != RECORDER)
    table = (
        *kept,
        *(extra_rsu(rsu) for rsu in scenario.rsus),
        *(shadow(name) for name in shadows),
        *((display(display_port),) if display_port is not None else ()),
    )
    if warner_cmd is not None:
        table = with_command_warner(table, warner_cmd)
    return table


def _write_toml(path: Path, data: dict[str, Any]) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(tomli_w.dumps(data).encode())
    return path


@dataclass(frozen=True, slots=True)
class LaunchPlan:
    """What the rig derives from a participant table for one run, before starting anything:
    each process's command line with its validated settings, the launch order, the lockstep
    participants in dependency order, the observers and the process under test."""

    settings: dict[str, BaseModel]
    commands: dict[str, list[str]]
    launch: tuple[str, ...]
    lockstep: tuple[str, ...]
    observers: tuple[str, ...]
    subject: str
    envs: dict[str, dict[str, str]] = field(default_factory=dict)
    """The environment of the processes that read theirs from it (`Participant.launch`)."""
    warm: dict[str, WarmStart] = field(default_factory=dict)
    """The processes of this project, as the module `main` a launcher starts warm."""


def plan_launch(table: tuple[Participant, ...], ctx: RunContext, cfg_dir: Path) -> LaunchPlan:
    """Validate every process's settings (ParticipantSettingsError naming the process and the
    field), write them to `cfg_dir/<name>.toml` and derive the rest from the table."""
    settings = build_settings(table, ctx)
    commands: dict[str, list[str]] = {}
    envs: dict[str, dict[str, str]] = {}
    warm: dict[str, WarmStart] = {}
    for p in table:
        config = _write_toml(cfg_dir / f"{p.name}.toml", settings_toml(settings[p.name]))
        if p.launch is None:
            commands[p.name] = [*entry_point(p.script, p.module), "--config", str(config)]
            warm[p.name] = WarmStart(p.module, (p.script, "--config", str(config)))
        else:
            commands[p.name], envs[p.name] = p.launch(settings[p.name], cfg_dir)
    return LaunchPlan(
        settings=settings,
        commands=commands,
        envs=envs,
        warm=warm,
        launch=tuple(p.name for p in table),
        lockstep=lockstep_order(table),
        observers=observers(table),
        subject=subject_of(table),
    )


def write_world_files(ctx: RunContext, geometry: WorldGeometry, cfg_dir: Path) -> None:
    """The intersection's geometry beside the configs, each extra RSU's (moved to its
    intersection) and a signed run's PKI."""
    _write_geometry(cfg_dir / GEOMETRY_FILE, geometry)
    for rsu in ctx.scenario.rsus:
        moved = moved_geometry(
            geometry, rsu.east_m, rsu.north_m, rsu.intersection_id, tls_id=rsu.name
        )
        _write_geometry(cfg_dir / geometry_file(rsu), moved)
    write_pki(ctx, cfg_dir)


def _write_geometry(path: Path, geometry: WorldGeometry) -> None:
    path.write_text(json.dumps(geometry.to_json_dict(), indent=1))
