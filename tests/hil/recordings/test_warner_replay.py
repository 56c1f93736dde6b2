"""Replay of a recording into a warner (`hil.recordings.warner_replay`): the comparison, bad
recordings, and a rig recording replayed into the same warner build giving the same decisions."""

from __future__ import annotations

import json
import re
import sys
from pathlib import Path

import pytest
from rich.console import Console
from support.lockstep_runs import warm_run_fn
from support.warning_messages import warning_message

from hil.cli.main import main
from hil.recordings.warner_replay import (
    DIFF_CSV,
    FIGURE,
    REPLAY_JSON,
    ReplayError,
    _warner_process,
    compare,
    read_recording,
    warner_setting,
)
from hil.scenarios import load_scenario
from rlrws.app.settings import WarnerAppSettings
from rlrws.bus.config import load_settings_file
from rlrws.bus.node import NodeSettings
from rlrws.messages.warning import WarningMessage

EXAMPLE = Path(__file__).resolve().parents[3] / "examples" / "zenoh_warner" / "warner.py"
COMMAND = f"{sys.executable} {EXAMPLE} --period 0.5"


def _w(t_s: float, value: float, color: str) -> WarningMessage:
    return warning_message(t_s=t_s, value=value, color=color, advised_accel_mps2=-value / 20)


def test_decisions_are_matched_by_time_and_their_differences_counted() -> None:
    recorded = [_w(0.0, 0.0, "green"), _w(1.0, 30.0, "yellow"), _w(2.0, 70.0, "red")]
    replayed = [
        _w(0.0, 0.0, "green"),
        _w(1.0, 5.0, "green"),
        _w(2.0, 70.0, "red"),
        _w(3, 1, "green"),
    ]
    body = compare(recorded, replayed)
    assert body["decisions"] == 3 and body["replayed_decisions"] == 4
    assert body["max_abs_du"] == pytest.approx(25.0)
    assert body["color_agreement"] == pytest.approx(2 / 3)
    assert body["first_warning_shift_s"] == pytest.approx(1.0)  # its first yellow-or-red: 2 s


def test_a_missing_or_foreign_file_is_refused_by_name(tmp_path: Path) -> None:
    with pytest.raises(ReplayError, match="cannot read recording"):
        read_recording(tmp_path / "none.mcap")
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(b"not an mcap file")
    with pytest.raises(ReplayError, match="bad.mcap"):
        read_recording(bad)


def test_the_cli_refuses_a_recording_that_is_not_there(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A recording that cannot be read is bad input (exit 2), as a bad scenario file is."""
    assert main(["replay", str(tmp_path / "none.mcap"), "--out", str(tmp_path)]) == 2
    assert "cannot read recording" in capsys.readouterr().err


def test_warner_settings_are_dotted_keys_with_toml_values() -> None:
    got = warner_setting(
        ["spat_timing.lag_bound_s=1.2", "spat_timing.lag_window = 40", "staleness.x=word"]
    )
    assert got == {
        "spat_timing": {"lag_bound_s": 1.2, "lag_window": 40},
        "staleness": {"x": "word"},
    }
    for bad, why in (
        ("lag_bound_s", "KEY=VALUE"),
        ("a..b=1", "KEY=VALUE"),
        ("node.name=x", "node"),
    ):
        with pytest.raises(ValueError, match=why):
            warner_setting([bad])


def test_a_warner_setting_reaches_the_replayed_warners_config(tmp_path: Path) -> None:
    node = NodeSettings(name="rlrws-warner")
    argv, _, warm = _warner_process(
        node,
        tmp_path / "config",
        "rlrws",
        None,
        tmp_path / "recording.mcap",
        warner_setting(["spat_timing.lag_bound_s=1.4"]),
    )
    config = load_settings_file(WarnerAppSettings, argv[argv.index("--config") + 1])
    assert warm is not None and warm.argv[1:] == tuple(argv[-2:])  # a fork gets the same file
    assert config.spat_timing.lag_bound_s == 1.4
    with pytest.raises(ReplayError, match="lag_bound_s"):
        _warner_process(
            node,
            tmp_path / "c2",
            "rlrws",
            None,
            tmp_path / "r.mcap",
            {"spat_timing": {"lag_bound_s": -1}},
        )


def test_the_cli_refuses_a_warner_setting_that_is_not_one(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    args = ["replay", str(tmp_path / "none.mcap"), "--warner-setting", "lag_bound_s"]
    assert main(args) == 2
    assert "KEY=VALUE" in capsys.readouterr().err


@pytest.fixture(scope="module")
def recording(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A lockstep rig run of the example warner: 6 s of single-red, SPaT from the start."""
    out = tmp_path_factory.mktemp("run")
    update = {"duration_s": 6.0, "v2x_range_m": 5000.0}
    run = warm_run_fn()(
        load_scenario("single-red").model_copy(update=update),
        warner="rlrws",
        driver=None,
        mode="lockstep",
        seed=None,
        out_dir=out,
        dut_core=False,
        warner_cmd=COMMAND,
    )
    assert run.ok, run.error
    return out / "recording.mcap"


@pytest.mark.hil
def test_a_rig_recording_replayed_into_the_same_warner_gives_the_same_decisions(
    recording: Path, tmp_path: Path
) -> None:
    out = tmp_path / "replay"
    argv = ["replay", str(recording), "--warner-cmd", COMMAND, "--out", str(out)]
    console = Console(record=True, width=120)
    assert main(argv, console=console) == 0
    assert re.search(r"done .* (\d+)/\1 recorded s", console.export_text())  # its progress
    body = json.loads((out / REPLAY_JSON).read_text())
    assert body["decisions"] == body["recorded_decisions"] == body["replayed_decisions"] >= 12
    assert body["max_abs_du"] == 0 and body["color_agreement"] == 1.0
    assert body["first_warning_shift_s"] in (0.0, None)
    rows = (out / DIFF_CSV).read_text().splitlines()
    assert len(rows) == body["decisions"] + 1
    assert (out / FIGURE).stat().st_size > 0


@pytest.mark.hil
def test_a_realtime_replay_feeds_the_inputs_on_the_wall_clock(
    recording: Path, tmp_path: Path
) -> None:
    """On the wall clock the decisions fall at other times than the recorded ones: what is
    compared is what the warner decided from the same inputs, not to the bit."""
    out = tmp_path / "replay"
    argv = ["replay", str(recording), "--warner-cmd", COMMAND, "--mode", "realtime"]
    assert main([*argv, "--out", str(out)]) == 0
    body = json.loads((out / REPLAY_JSON).read_text())
    assert body["mode"] == "realtime" and body["replayed_decisions"] >= 10
    statuses = {json.loads(line)["status"] for line in (out / "replay_warnings.jsonl").open()}
    assert "ok" in statuses  # it had SPaT and fixes, as the recorded warner did
