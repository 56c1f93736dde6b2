"""The participant table: the configs, launch order and lockstep roles the rig derives from it.

No process is started here; `test_closed_loop.py` runs the real table end to end."""

from __future__ import annotations

import dataclasses
import tomllib
from pathlib import Path
from typing import Any

import pytest
from pydantic import BaseModel, ConfigDict

from hil.run.dut_command import with_command_warner
from hil.run.launch import plan_launch
from hil.run.participants import (
    HUB_MODULE,
    PARTICIPANTS,
    RIG,
    VEHICLE_CAN,
    Mode,
    Participant,
    ParticipantSettingsError,
    RunContext,
    access_policy,
    batches_for,
    build_settings,
    extra_rsu,
    geometry_file,
    settings_toml,
    shadow,
    warm_modules,
    write_pki,
)
from hil.scenarios import load_scenario
from hil.scenarios.model import Scenario
from obu_sim.settings import ObuSettings
from rlrws.app.settings import WarnerAppSettings
from rlrws.bus import keys
from rlrws.bus.access import acl_config
from rlrws.bus.config import load_settings_file
from rlrws.bus.node import NodeSettings
from rlrws.bus.recorder import RecorderSettings
from rsu_sim.settings import RsuSettings


def _ctx(tmp_path: Path, mode: Mode = "lockstep") -> RunContext:
    sc = load_scenario("platoon-red")
    return RunContext(sc, mode, "run-1", 7999, 0.0, tmp_path)


def _by_name(name: str) -> Participant:
    return next(p for p in PARTICIPANTS if p.name == name)


def test_the_rig_table_gives_todays_launch_and_lockstep_order(tmp_path: Path) -> None:
    plan = plan_launch(PARTICIPANTS, _ctx(tmp_path), tmp_path / "config")
    assert plan.launch == ("rlrws-warner", "recorder", "rsu-sim", "obu-sim")
    assert plan.lockstep == ("rsu-sim", "obu-sim", "rlrws-warner")
    assert plan.observers == ("recorder",)
    assert plan.subject == "rlrws-warner"
    models = {name: type(s) for name, s in plan.settings.items()}
    assert models == {
        "rlrws-warner": WarnerAppSettings,
        "recorder": RecorderSettings,
        "rsu-sim": RsuSettings,
        "obu-sim": ObuSettings,
    }
    for name, argv in plan.commands.items():
        assert argv[-2:] == ["--config", str(tmp_path / "config" / f"{name}.toml")]


def test_the_warm_modules_are_the_hubs_and_the_tables() -> None:
    """A participant names its module once: the zygote warms the hub's and each module of the
    table's processes of this project (a shadow or an extra RSU adds none, a command DUT is
    started cold)."""
    assert warm_modules() == (
        "rlrws.bus.hub",
        "rlrws.app.main",
        "rlrws.bus.recorder",
        "rsu_sim.main",
        "obu_sim.main",
    )
    (rsu,) = load_scenario("single-red-two-rsus").rsus
    assert warm_modules((*PARTICIPANTS, shadow("baseline"), extra_rsu(rsu))) == warm_modules()
    table = with_command_warner(PARTICIPANTS, "my-warner --fast")
    assert "rlrws.app.main" not in warm_modules(table)
    assert warm_modules(table)[0] == HUB_MODULE


@pytest.mark.parametrize("mode", ["lockstep", "realtime"])
def test_written_toml_gives_the_processes_the_settings_built(tmp_path: Path, mode: Mode) -> None:
    ctx = _ctx(tmp_path, mode)
    plan = plan_launch(PARTICIPANTS, ctx, tmp_path / "config")
    for p in PARTICIPANTS:
        loaded = load_settings_file(p.model, tmp_path / "config" / f"{p.name}.toml")
        built = plan.settings[p.name]
        if hasattr(built, "geometry_file"):  # relative to the config file, as a process reads it
            built = built.model_copy(
                update={"geometry_file": tmp_path / "config" / built.geometry_file}
            )
        assert loaded == built, p.name
    obu = plan.settings["obu-sim"]
    assert isinstance(obu, ObuSettings)
    assert (obu.radar_enabled, obu.seed) == (ctx.scenario.lead_info == "radar", ctx.scenario.seed)
    assert obu.node.bus.endpoints == ["tcp/127.0.0.1:7999"] and obu.node.time_mode == mode
    recorder = plan.settings["recorder"]
    assert isinstance(recorder, RecorderSettings)
    assert recorder.node.time_mode == "realtime" and not recorder.decode
    assert recorder.log_time == ("delivery" if mode == "lockstep" else "clock")


def test_the_recorder_serves_foxglove_only_when_the_run_asks(tmp_path: Path) -> None:
    plain = plan_launch(PARTICIPANTS, _ctx(tmp_path), tmp_path / "plain").settings["recorder"]
    assert isinstance(plain, RecorderSettings) and plain.foxglove is None
    assert "foxglove" not in (tmp_path / "plain" / "recorder.toml").read_text()
    ctx = dataclasses.replace(_ctx(tmp_path), foxglove_port=8800)
    plan_launch(PARTICIPANTS, ctx, tmp_path / "live")
    live = load_settings_file(RecorderSettings, tmp_path / "live" / "recorder.toml")
    assert live.foxglove is not None and (live.foxglove.host, live.foxglove.port) == (
        "127.0.0.1",
        8800,
    )


def test_a_bad_value_fails_before_any_process_with_the_field_named(tmp_path: Path) -> None:
    obu = _by_name("obu-sim")
    broken = dataclasses.replace(obu, settings=lambda ctx: {**obu.settings(ctx), "seed": "x"})
    table = tuple(broken if p is obu else p for p in PARTICIPANTS)
    with pytest.raises(ParticipantSettingsError, match=r"obu-sim settings(.|\n)*seed"):
        plan_launch(table, _ctx(tmp_path), tmp_path / "config")
    assert not (tmp_path / "config").exists()  # validated before anything is written


class _ShadowSettings(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid")

    node: NodeSettings
    label: str


def _shadow(ctx: RunContext) -> dict[str, Any]:
    return {"node": ctx.node("shadow"), "label": "trivial"}


def test_one_more_entry_is_one_more_process_in_every_list(tmp_path: Path) -> None:
    # listed first (launched first), yet downstream of obu-sim in lockstep: it reads its keys
    extra = Participant(
        "shadow",
        "shadow-warner",
        "shadow.main",
        "participant",
        _ShadowSettings,
        _shadow,
        reads=(keys.OBU_V2X, keys.OBU_GNSS),
        writes=("shadow/warning",),
    )
    display = Participant(
        "display",
        "rlrws-display",
        "display.main",
        "observer",
        _ShadowSettings,
        lambda ctx: {"node": ctx.node("display"), "label": "x"},
        reads=(keys.WARNER_WARNING,),
    )
    table = (extra, *PARTICIPANTS, display)
    plan = plan_launch(table, _ctx(tmp_path), tmp_path / "config")
    assert plan.launch == ("shadow", "rlrws-warner", "recorder", "rsu-sim", "obu-sim", "display")
    assert plan.lockstep == ("rsu-sim", "obu-sim", "shadow", "rlrws-warner")
    assert plan.observers == ("recorder", "display")
    assert plan.subject == "rlrws-warner"
    assert plan.commands["shadow"][-1] == str(tmp_path / "config" / "shadow.toml")
    written = tomllib.loads((tmp_path / "config" / "shadow.toml").read_text())
    assert written["label"] == "trivial" and written["node"]["name"] == "shadow"
    assert build_settings(table, _ctx(tmp_path)).keys() == set(plan.launch)
    # and it starts warm in a campaign, and the hub lets it put and hear exactly its keys
    assert {"shadow.main", "display.main"} <= set(warm_modules(table))
    users = access_policy(table, "r1").users
    assert users["shadow"].publishes == ("shadow/warning",)
    assert users["display"].subscribes == (keys.WARNER_WARNING,)


def test_a_shadow_warner_hears_what_the_warner_hears_and_drives_nothing(tmp_path: Path) -> None:
    table = (*PARTICIPANTS, shadow("baseline"))
    plan = plan_launch(table, _ctx(tmp_path), tmp_path / "config")
    assert plan.launch[-1] == "shadow-baseline" and plan.subject == "rlrws-warner"
    assert plan.lockstep == ("rsu-sim", "obu-sim", "rlrws-warner", "shadow-baseline")
    assert plan.commands["shadow-baseline"][:-2] == plan.commands["rlrws-warner"][:-2]
    settings = plan.settings["shadow-baseline"]
    assert isinstance(settings, WarnerAppSettings)
    assert settings.node.name == "shadow-baseline" and settings.warner.algorithm == "baseline"
    assert settings.warning_key == "shadow/baseline/warning" and not settings.cluster_frame
    written = tomllib.loads((tmp_path / "config" / "shadow-baseline.toml").read_text())
    assert written["warning_key"] == "shadow/baseline/warning"
    assert written["cluster_frame"] is False
    entry = shadow("baseline")
    assert entry.reads == _by_name("rlrws-warner").reads
    assert entry.writes == ("shadow/baseline/warning",)  # not the vehicle CAN
    assert not entry.under_test


def test_a_warning_key_is_checked_like_any_key() -> None:
    with pytest.raises(ValueError, match="key chunk"):
        WarnerAppSettings(node=NodeSettings(name="w"), warning_key="shadow/a b/warning")


def test_the_scenarios_warner_settings_reach_the_warners_config(tmp_path: Path) -> None:
    ctx = _ctx(tmp_path)
    sc = ctx.scenario.with_warner_settings({"mpc": {"ref_decel_mps2": 1.0}})
    ctx = RunContext(sc, "lockstep", "run-1", 7999, 0.0, tmp_path)
    warner = build_settings((_by_name("rlrws-warner"),), ctx)["rlrws-warner"]
    assert isinstance(warner, WarnerAppSettings)
    assert warner.warner.mpc.ref_decel_mps2 == 1.0 and warner.warner.algorithm == "rlrws"
    assert settings_toml(warner)["warner"] == {"mpc": {"ref_decel_mps2": 1.0}, "algorithm": "rlrws"}


def test_the_scenarios_warner_app_settings_reach_the_warners_config(tmp_path: Path) -> None:
    """A scenario's `warner_app` table sets the warner process's own settings (the SPaT lag
    bound here); a setting that is not one is refused at load, naming it."""
    ctx = _ctx(tmp_path)
    data = {**ctx.scenario.model_dump(exclude_unset=True), "warner_app": {}}
    data["warner_app"] = {"spat_timing": {"lag_bound_s": 1.4}}
    ctx = RunContext(Scenario.model_validate(data), "lockstep", "run-1", 7999, 0.0, tmp_path)
    warner = build_settings((_by_name("rlrws-warner"),), ctx)["rlrws-warner"]
    assert isinstance(warner, WarnerAppSettings) and warner.spat_timing.lag_bound_s == 1.4
    data["warner_app"] = {"spat_timing": {"lag_bound_s": 0.1}}
    with pytest.raises(ValueError, match="lag_bound_s 0.1 is below"):
        Scenario.model_validate(data)
    data["warner_app"] = {"node": {"name": "x"}}
    with pytest.raises(ValueError, match="node: set by the rig"):
        Scenario.model_validate(data)


def test_an_extra_rsu_is_one_more_entry_before_the_obu_that_hears_it(tmp_path: Path) -> None:
    sc = load_scenario("single-red-two-rsus")
    ctx = RunContext(sc, "lockstep", "run-1", 7999, 0.0, tmp_path)
    (rsu,) = sc.rsus
    table = (*PARTICIPANTS, extra_rsu(rsu))
    plan = plan_launch(table, ctx, tmp_path / "config")
    assert plan.launch == ("rlrws-warner", "recorder", "rsu-sim", "obu-sim", "rsu-east")
    assert plan.lockstep == ("rsu-sim", "rsu-east", "obu-sim", "rlrws-warner")
    extra = load_settings_file(RsuSettings, tmp_path / "config" / "rsu-east.toml")
    assert extra.node.name == "rsu-east"
    assert extra.truth_key == keys.truth_signal("rsu-east") != keys.TRUTH_SIGNAL
    assert extra.geometry_file == tmp_path / "config" / geometry_file(rsu)
    assert extra.air == plan.settings["rsu-sim"].air  # type: ignore[attr-defined]


def test_a_signed_run_gets_its_pki_and_every_config_names_it(tmp_path: Path) -> None:
    base = _ctx(tmp_path)
    signed_sc = Scenario.model_validate({**base.scenario.model_dump(), "v2x_security": "signed"})
    ctx = dataclasses.replace(base, scenario=signed_sc)
    plan = plan_launch((*PARTICIPANTS, shadow("baseline")), ctx, tmp_path / "config")
    write_pki(ctx, tmp_path / "config")
    configs = {
        name: load_settings_file(type(model), tmp_path / "config" / f"{name}.toml")
        for name, model in plan.settings.items()
    }
    rsu, obu = configs["rsu-sim"], configs["obu-sim"]
    assert isinstance(rsu, RsuSettings) and isinstance(obu, ObuSettings)
    assert rsu.signing is not None and rsu.signing.signer().certificate.psids == {0x82}
    assert obu.signing is not None and obu.signing.signer().certificate.psids == {0x20}
    for name in ("rlrws-warner", "shadow-baseline"):
        warner = configs[name]
        assert isinstance(warner, WarnerAppSettings) and warner.security.require_signatures
        assert warner.security.verifier(lambda _frame: None) is not None
    # an unsigned run's configs say nothing of security, as before
    write_pki(base, tmp_path / "plain")
    assert not (tmp_path / "plain").exists()
    unsigned = {
        p.name: settings_toml(s)
        for p, s in zip(PARTICIPANTS, build_settings(PARTICIPANTS, base).values(), strict=True)
    }
    assert not any("signing" in c or "security" in c for c in unsigned.values())


def test_the_hubs_access_control_is_the_tables_keys() -> None:
    """Each process may put only on what its entry writes (and its own control keys), and
    subscribe only to what it reads; the recorder writes nothing; the rig alone grants."""
    table = (*PARTICIPANTS, shadow("baseline"))
    policy = access_policy(table, "run-1")
    acl = acl_config(policy)
    prefix = "rlrws/run-1/"

    def allowed(user: str, message: str, flow: str) -> set[str]:
        ids = next(p["rules"] for p in acl["policies"] if p["subjects"] == [user])
        return {
            key.removeprefix(prefix)
            for r in acl["rules"]
            if r["id"] in ids and message in r["messages"] and flow in r["flows"]
            for key in r["key_exprs"]
        }

    control = {"node/{}/status", "@clock/ack/{}"}
    for p in table:
        own = {c.format(p.name) for c in control}
        assert allowed(p.name, "put", "ingress") == set(p.writes) | own, p.name
        grants = {keys.CLOCK_GRANT, keys.clock_grant(p.name)}
        assert allowed(p.name, "declare_subscriber", "ingress") == set(p.reads) | grants, p.name
    assert allowed("recorder", "put", "ingress") == {c.format("recorder") for c in control}
    assert keys.CLOCK_GRANT in allowed(RIG, "put", "ingress")
    assert allowed(RIG, "declare_subscriber", "ingress") >= {
        keys.WARNER_WARNING,
        keys.shadow_warning("baseline"),
    }
    assert policy.writers()[VEHICLE_CAN] == ("obu-sim", "rlrws-warner")


def test_the_configs_name_the_credentials_file_and_hold_no_secret(tmp_path: Path) -> None:
    ctx = dataclasses.replace(_ctx(tmp_path), credentials_dir=tmp_path / "creds")
    plan = plan_launch(PARTICIPANTS, ctx, tmp_path / "config")
    for p in PARTICIPANTS:
        text = (tmp_path / "config" / f"{p.name}.toml").read_text()
        bus = tomllib.loads(text)["node"]["bus"]
        assert bus["credentials_file"] == str(tmp_path / "creds" / f"{p.name}.json")
        assert "password" not in text
        assert plan.commands[p.name][-2:] == [
            "--config",
            str(tmp_path / "config" / f"{p.name}.toml"),
        ]


def test_a_run_of_the_projects_processes_batches_in_lockstep(tmp_path: Path) -> None:
    assert batches_for(PARTICIPANTS)
    ctx = dataclasses.replace(_ctx(tmp_path), lockstep_batches=True)
    plan = plan_launch(PARTICIPANTS, ctx, tmp_path / "config")
    batching = {name: s.node.lockstep_batches for name, s in plan.settings.items()}  # type: ignore[attr-defined]
    # the recorder's own node runs on the wall clock: it reads batches, it never puts one
    assert batching == {"rlrws-warner": True, "recorder": False, "rsu-sim": True, "obu-sim": True}


def test_a_run_with_a_command_under_test_does_not_batch() -> None:
    """The command reads the single envelopes of docs/protocol.md."""
    assert not batches_for(with_command_warner(PARTICIPANTS, "my-warner --fast"))
