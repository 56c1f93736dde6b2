"""A recording replayed to the pages over the WebSocket (the app served in the test's thread, a
plain WebSocket client as the page): its speed, pause and seek on a clock of the test's own,
and the errors a page or a user gets."""

from __future__ import annotations

import json
import urllib.request
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from mcap.writer import Writer
from support.cli_errors import assert_refused, call
from support.display_recordings import warning, write_warnings_recording
from support.display_server import frames_until, serving
from websockets.sync.client import ClientConnection, connect

from hil.display.app import make_app
from hil.display.main import main
from hil.display.recording import RecordingError, load_recording
from hil.display.replay import ReplaySource
from rlrws.bus import keys, mcap_format
from rlrws.bus.recorder import McapSink
from rlrws.common.display import cue_js_config


class Wall:
    """The replay's wall clock, moved by the test."""

    def __init__(self) -> None:
        self.now_s = 0.0

    def __call__(self) -> float:
        return self.now_s


@pytest.fixture(scope="module")
def recording(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("display") / "warnings.mcap"
    return write_warnings_recording(path, [warning(float(t), 10.0 * t) for t in range(1, 9)])


Replay = tuple[ClientConnection, Wall]


@pytest.fixture
def replay(recording: Path) -> Iterator[Replay]:
    wall = Wall()
    source = ReplaySource(load_recording(recording), wall_s=wall)
    with serving(make_app(source)) as port, connect(f"ws://127.0.0.1:{port}/ws") as ws:
        yield ws, wall


_until = frames_until


def _send(ws: ClientConnection, control: dict[str, Any]) -> None:
    ws.send(json.dumps(control))


def _clock(ws: ClientConnection, t_s: float) -> list[dict[str, Any]]:
    return _until(ws, lambda f: f["type"] == "clock" and f["t_s"] == pytest.approx(t_s))


def _get(port: int, path: str) -> str:
    with urllib.request.urlopen(f"http://127.0.0.1:{port}{path}", timeout=10) as response:
        assert response.status == 200
        return str(response.read().decode())


def test_the_page_gets_the_hello_with_the_cue_config_and_the_pages_are_served(
    recording: Path,
) -> None:
    source = ReplaySource(load_recording(recording), wall_s=Wall())
    with serving(make_app(source)) as port:
        with connect(f"ws://127.0.0.1:{port}/ws") as ws:
            hello = json.loads(ws.recv(timeout=10))["frames"][0]
        assert hello["type"] == "hello" and hello["source"] == "replay"
        assert hello["cue_config"] == cue_js_config()
        assert (hello["start_s"], hello["end_s"]) == (0.0, 9.0)
        for page in ("/static/driver.js", "/static/rig.js", "/static/display.css"):
            _get(port, page)
        assert "RlrwsCue" in _get(port, "/static/cue.js")
        assert 'id="cue"' in _get(port, "/") and 'id="diagram"' in _get(port, "/rig")


def test_the_replay_moves_at_its_speed_and_stands_while_paused(
    replay: Replay,
) -> None:
    ws, wall = replay
    wall.now_s = 2.5  # x1: 2.5 s of the run, the warnings of t = 1 and 2
    frames = _clock(ws, 2.5)
    assert [f["t_s"] for f in frames if f["type"] == "warning"] == [1.0, 2.0]
    _send(ws, {"action": "speed", "value": 2})
    _until(ws, lambda f: f["type"] == "clock" and f["speed"] == 2.0)
    wall.now_s = 3.5  # x2: one wall second is two of the run
    frames = _clock(ws, 4.5)
    assert [f["t_s"] for f in frames if f["type"] == "warning"] == [3.0, 4.0]
    _send(ws, {"action": "pause"})
    _until(ws, lambda f: f["type"] == "clock" and f["paused"])
    wall.now_s = 10.0
    _send(ws, {"action": "play"})
    _until(ws, lambda f: f["type"] == "clock" and not f["paused"])
    wall.now_s = 10.25  # the paused time did not count
    _clock(ws, 5.0)


def test_a_seek_resets_the_pages_with_everything_before_it(
    replay: Replay,
) -> None:
    ws, wall = replay
    _send(ws, {"action": "pause"})
    _send(ws, {"action": "seek", "t_s": 6.2})
    frames = _until(ws, lambda f: f["type"] == "reset")
    frames = _clock(ws, 6.2)
    warnings = [f for f in frames if f["type"] == "warning"]
    assert [w["t_s"] for w in warnings] == [1.0, 2.0, 3.0, 4.0, 5.0, 6.0]
    assert warnings[-1]["value"] == 60.0
    truth = [f["t_s"] for f in frames if f["type"] == "truth"]
    assert truth[0] == 0.0 and truth[-1] == 6.0
    _send(ws, {"action": "seek", "t_s": 99.0})  # clipped to the end, which is said
    _until(ws, lambda f: f["type"] == "reset")
    wall.now_s = 1.0
    _until(ws, lambda f: f["type"] == "run" and f["state"] == "ended")


@pytest.mark.parametrize(
    ("control", "error"),
    [
        ({"action": "speed", "value": 50}, "replay speed must be 1 to 20"),
        ({"action": "speed", "value": 0.5}, "replay speed must be 1 to 20"),
        ({"action": "seek", "t_s": "soon"}, "seek needs a number"),
        ({"action": "rewind"}, "unknown control action"),
    ],
)
def test_a_bad_control_gets_an_error_frame_and_changes_nothing(
    replay: Replay, control: dict[str, Any], error: str
) -> None:
    ws, _wall = replay
    _send(ws, control)
    (frame,) = _until(ws, lambda f: f["type"] == "error")[-1:]
    assert error in frame["text"]
    ws.send("not json")
    assert _until(ws, lambda f: f["type"] == "error")[-1]["text"]


def test_a_raw_only_recording_is_decoded_on_demand(recording: Path) -> None:
    """The test recording has raw channels only, as a run's without --decode."""
    rec = load_recording(recording)
    assert {s.suffix for s in rec.samples} == {"warner/warning", "truth/vehicles"}


@pytest.mark.parametrize("content", [None, b"", b"not an mcap file at all"])
def test_a_missing_or_corrupt_recording_is_one_line_and_exit_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], content: bytes | None
) -> None:
    path = tmp_path / "bad.mcap"
    if content is not None:
        path.write_bytes(content)
    with pytest.raises(RecordingError):
        load_recording(path)
    assert main(["--replay", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("rlrws-display: ") and err.count("\n") == 1 and str(path) in err


@pytest.mark.parametrize("host", ["0.0.0.0", "192.168.1.10", "localhost", "::"])
def test_the_display_refuses_to_bind_anything_but_loopback(
    recording: Path, capsys: pytest.CaptureFixture[str], host: str
) -> None:
    assert main(["--replay", str(recording), "--host", host]) == 2
    err = capsys.readouterr().err
    assert "127.0.0.1 only" in err and err.count("\n") == 1


def test_bad_arguments_exit_2_in_one_line(
    recording: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["--replay", str(recording), "--speed", "40"]) == 2
    assert main(["--endpoint", "tcp/127.0.0.1:7447"]) == 2  # no run id
    assert main(["--endpoint", "tcp/10.0.0.1:7447", "--run-id", "r"]) == 2
    assert main(["--endpoint", "tcp/127.0.0.1:7447", "--run-id", "r",
                 "--credentials", str(tmp_path / "none.json")]) == 2  # fmt: skip
    lines = capsys.readouterr().err.splitlines()
    assert len(lines) == 4 and all(line.startswith("rlrws-display: ") for line in lines)


@settings(
    max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(data=st.binary(max_size=600), header=st.sampled_from([b"", b"\x89MCAP0\r\n"]))
def test_fuzzed_recordings_are_refused_with_a_recording_error(
    data: bytes, header: bytes, tmp_path: Path
) -> None:
    path = tmp_path / "fuzz.mcap"
    path.write_bytes(header + data)
    with pytest.raises(RecordingError, match="fuzz.mcap"):
        load_recording(path)


def test_a_recording_without_a_shown_key_is_refused(tmp_path: Path) -> None:
    """A valid MCAP (its channels are none the display shows) is refused naming what it
    looks for."""
    empty = tmp_path / "empty.mcap"
    sink = McapSink(empty, {"run_id": "x"}, 0)
    sink.finish()
    with pytest.raises(RecordingError, match="no raw channel the display shows"):
        load_recording(empty)


def test_a_torn_message_is_left_out_and_the_others_are_shown(tmp_path: Path) -> None:
    path = tmp_path / "torn.mcap"
    good = warning(1.0, 30.0).to_json_bytes()
    with path.open("wb") as file:
        writer = Writer(file)
        writer.start()
        schema = writer.register_schema(mcap_format.RAW_SCHEMA_NAME, "jsonschema", b"{}")
        topic = mcap_format.raw_topic("rlrws-warner", keys.WARNER_WARNING)
        meta = {"publisher": "rlrws-warner", "key": keys.WARNER_WARNING}
        channel = writer.register_channel(topic, "json", schema, meta)
        for t_ns, data in ((1, mcap_format.raw_message(good, 1.0, 1.0)), (2, b"not json")):
            writer.add_message(channel, t_ns * 1_000_000_000, data, t_ns * 1_000_000_000)
        writer.finish()
    rec = load_recording(path)
    assert rec.skipped == 1 and [s.payload for s in rec.samples] == [good]


def test_five_typical_mistakes_get_one_line_and_exit_2(recording: Path, tmp_path: Path) -> None:
    """The project's error style (`support.cli_errors`): a missing recording, a misspelt key,
    a string for a number, a file that is not TOML, a mistyped option."""
    texts = {
        "misspelt": f'replay = "{recording}"\nprot = 8080\n',
        "quoted": f'replay = "{recording}"\nport = "8080"\n',
        "not_toml": "a = [\n",
    }
    for name, text in texts.items():
        (tmp_path / f"{name}.toml").write_text(text, encoding="utf-8")
    mistakes = [
        (["--replay", str(tmp_path / "none.mcap")], "cannot read recording"),
        (["--config", str(tmp_path / "misspelt.toml")], "prot: unknown key; did you mean 'port'"),
        (["--config", str(tmp_path / "quoted.toml")], "port: a number, not the string '8080'"),
        (["--config", str(tmp_path / "not_toml.toml")], "is not valid .toml"),
        (["--replay", str(recording), "--sped", "2"], "did you mean '--speed'?"),
    ]
    for argv, expected in mistakes:
        code, stderr = call(main, argv)
        assert_refused(code, stderr, prog="rlrws-display")
        assert expected in stderr, (argv, stderr)
