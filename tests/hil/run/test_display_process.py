"""The display as a process of a run: read-only rights on the bus, an observer of the run,
its settings written and validated as every process's."""

from __future__ import annotations

from pathlib import Path

import pytest
from pydantic import ValidationError

from hil.run.credentials import main as credentials_main
from hil.run.display_process import DISPLAY, DISPLAY_READS, DisplaySettings, display
from hil.run.launch import plan_launch, run_table
from hil.run.participants import PARTICIPANTS, RunContext, access_policy, observers
from hil.scenarios import load_scenario
from rlrws.bus.access import acl_config, load_credentials, load_hub_access


def _table(port: int | None) -> tuple:
    return run_table(
        load_scenario("single-red"), record=True, shadows=(), warner_cmd=None, display_port=port
    )


def test_the_display_is_in_the_table_only_when_asked() -> None:
    assert DISPLAY not in [p.name for p in _table(None)]
    table = _table(8123)
    assert table[-1].name == DISPLAY and DISPLAY in observers(table)


def test_the_display_may_read_what_it_shows_and_write_nothing() -> None:
    policy = access_policy((*PARTICIPANTS, display(8123)), "run-1")
    rights = policy.users[DISPLAY]
    assert rights.publishes == () and rights.subscribes == DISPLAY_READS
    assert all(DISPLAY not in users for users in policy.writers().values())
    acl = acl_config(policy)
    puts = {
        key
        for rule in acl["rules"]
        if rule["id"].startswith(f"{DISPLAY}-") and rule["flows"] == ["ingress"]
        and "put" in rule["messages"]
        for key in rule["key_exprs"]
    }  # fmt: skip
    # what it may put: its own heartbeat and lockstep ack (every node's), no data key
    assert puts == {"rlrws/run-1/node/display/status", "rlrws/run-1/@clock/ack/display"}


def test_the_rig_writes_the_displays_config_with_its_credentials(tmp_path: Path) -> None:
    table = _table(8123)
    ctx = RunContext(
        load_scenario("single-red"), "lockstep", "run-1", 7447, 0.0, tmp_path, tmp_path / "creds"
    )
    plan = plan_launch(table, ctx, tmp_path / "config")
    settings = plan.settings[DISPLAY]
    assert isinstance(settings, DisplaySettings)
    assert settings.port == 8123 and settings.host == "127.0.0.1"
    assert settings.node is not None and settings.node.time_mode == "realtime"
    assert settings.node.bus.credentials_file == tmp_path / "creds" / "display.json"
    assert plan.commands[DISPLAY][-2:] == ["--config", str(tmp_path / "config" / "display.toml")]
    assert (
        "rlrws-display" in plan.commands[DISPLAY][0] or "hil.display.main" in plan.commands[DISPLAY]
    )


@pytest.mark.parametrize("host", ["0.0.0.0", "localhost", "10.1.2.3"])
def test_the_display_settings_refuse_any_host_but_loopback(host: str) -> None:
    with pytest.raises(ValidationError, match="127.0.0.1 only"):
        DisplaySettings(host=host, replay="r.mcap")


def test_the_display_shows_one_source() -> None:
    with pytest.raises(ValidationError, match="either"):
        DisplaySettings()
    with pytest.raises(ValidationError, match="either"):
        DisplaySettings(replay="r.mcap", node={"name": "display"})


def test_credentials_by_hand_give_the_display_its_read_only_user(tmp_path: Path) -> None:
    out = tmp_path / "creds"
    assert credentials_main(["--run-id", "example", "--out", str(out), "--display"]) == 0
    rights = load_hub_access(out / "access.json").policy.users[DISPLAY]
    assert rights.publishes == () and rights.subscribes == DISPLAY_READS
    assert load_credentials(out / "display.json").user == DISPLAY
    assert credentials_main(["--run-id", "example", "--out", str(tmp_path / "no")]) == 0
    assert not (tmp_path / "no" / "display.json").exists()
