"""Any command as the device under test (`hil.run.dut_command`): what it is told, and a DUT that
never answers or dies fails the run with that reason within its timeout."""

from __future__ import annotations

import json
import os
import stat
import sys
from pathlib import Path

import pytest
import zenoh
from support import SUPPORT_DIR
from support.lockstep_runs import warm_run_fn

from hil.run.dut_command import (
    DutSettings,
    DutSilence,
    DutSilent,
    command_warner,
    dut_environment,
    split_command,
    with_command_warner,
    zenoh_config_dict,
)
from hil.run.participants import PARTICIPANTS, WARNER, lockstep_order, subject_of
from hil.scenarios import load_scenario
from rlrws.bus.config import BusSettings, check_loopback_only, zenoh_config
from rlrws.bus.node import NodeSettings

SILENT = SUPPORT_DIR / "silent_dut.py"


def test_the_command_is_split_like_a_shell_would_but_refused_when_empty_or_unbalanced() -> None:
    assert split_command("python -m x --name 'a b'") == ["python", "-m", "x", "--name", "a b"]
    with pytest.raises(ValueError, match="empty"):
        split_command("   ")
    with pytest.raises(ValueError, match="quotation"):
        split_command("python 'x")


def test_the_command_takes_the_warners_place_name_keys_and_lockstep_order() -> None:
    table = with_command_warner(PARTICIPANTS, "my-warner --fast")
    dut = next(p for p in table if p.name == WARNER)
    assert dut.launch is not None and dut.model is DutSettings
    assert subject_of(table) == WARNER
    assert lockstep_order(table) == lockstep_order(PARTICIPANTS)
    assert [p.name for p in table] == [p.name for p in PARTICIPANTS]


def test_the_zenoh_config_file_is_the_projects_own_session_config(tmp_path: Path) -> None:
    bus = BusSettings(run_id="r1", endpoints=["tcp/127.0.0.1:7999"])
    body = zenoh_config_dict(zenoh_config(bus))
    assert body["connect"]["endpoints"] == ["tcp/127.0.0.1:7999"]
    assert body["scouting"]["multicast"]["enabled"] is False
    path = tmp_path / "z.json5"
    path.write_text(json.dumps(body))
    check_loopback_only(zenoh.Config.from_file(str(path)))  # Zenoh reads it as it is


def test_the_environment_names_the_config_the_run_and_the_clock(tmp_path: Path) -> None:
    settings = DutSettings(
        node=NodeSettings(
            name=WARNER,
            time_mode="lockstep",
            utc_epoch="2026-06-01T12:00:00Z",
            bus=BusSettings(run_id="r1", endpoints=["tcp/127.0.0.1:7999"]),
        )
    )
    env = dut_environment(settings, tmp_path / "z.json5", tmp_path / "geometry.json")
    assert env["RLRWS_ZENOH_CONFIG"] == str(tmp_path / "z.json5")
    assert env["RLRWS_RUN_ID"] == "r1" and env["RLRWS_KEY_PREFIX"] == "rlrws/r1"
    assert env["RLRWS_CLOCK"] == "lockstep" and env["RLRWS_NODE_NAME"] == WARNER
    assert env["RLRWS_UTC_EPOCH"] == "2026-06-01T12:00:00+00:00"


def test_the_zenoh_file_is_private_from_its_creation(tmp_path: Path) -> None:
    dut = command_warner("true")
    settings = DutSettings(
        node=NodeSettings(
            name=WARNER, bus=BusSettings(run_id="r1", endpoints=["tcp/127.0.0.1:7999"])
        )
    )
    assert dut.launch is not None
    argv, env = dut.launch(settings, tmp_path)
    assert argv == ["true"]
    mode = stat.S_IMODE(os.stat(env["RLRWS_ZENOH_CONFIG"]).st_mode)
    assert mode == 0o600


def test_silence_counts_from_the_last_warning() -> None:
    now = [0.0]
    watch = DutSilence(WARNER, 2.0, clock=lambda: now[0])
    watch.check(0)
    now[0] = 1.9
    watch.check(0)
    now[0] = 3.0
    watch.check(1)  # a warning came: the count starts again
    now[0] = 4.9
    watch.check(1)
    now[0] = 5.1
    with pytest.raises(DutSilent, match="no warning after its 1th for 2.0 s"):
        watch.check(1)


def _run(tmp_path: Path, command: str, mode: str, duration_s: float = 5.0):
    scenario = load_scenario("single-red").model_copy(update={"duration_s": duration_s})
    return warm_run_fn()(
        scenario,
        warner="rlrws",
        driver=None,
        mode=mode,
        seed=None,
        out_dir=tmp_path,
        dut_core=False,
        warner_cmd=command,
        dut_timeout_s=2.0,
    )


@pytest.mark.processes
def test_a_dut_that_dies_fails_the_run_naming_it_and_its_exit_code(tmp_path: Path) -> None:
    result = _run(tmp_path, f"{sys.executable} -c 'import sys; sys.exit(3)'", "lockstep")
    assert not result.ok
    assert "rlrws-warner exited with code 3" in (result.error or "")
    assert json.loads((tmp_path / "run.json").read_text())["status"] == "error"


@pytest.mark.processes
def test_a_dut_that_never_connects_fails_the_lockstep_run_within_its_timeout(
    tmp_path: Path,
) -> None:
    result = _run(tmp_path, f"{sys.executable} -c 'import time; time.sleep(60)'", "lockstep")
    assert not result.ok
    assert f"{WARNER} not alive 2.0 s after the rig's processes were" in (result.error or "")


@pytest.mark.processes
def test_a_dut_alive_but_never_acking_fails_the_lockstep_run(tmp_path: Path) -> None:
    result = _run(tmp_path, f"{sys.executable} {SILENT}", "lockstep")
    assert not result.ok
    error = result.error or ""
    assert "AckTimeoutError" in error and WARNER in error


@pytest.mark.processes
def test_a_dut_that_never_warns_fails_the_realtime_run(tmp_path: Path) -> None:
    result = _run(tmp_path, f"{sys.executable} {SILENT}", "realtime", duration_s=20.0)
    assert not result.ok
    assert "DutSilent" in (result.error or "") and "no warning for 2.0 s" in (result.error or "")
    run = json.loads((tmp_path / "run.json").read_text())
    assert run["warner"] == "external" and run["warner_cmd"].endswith(str(SILENT))
