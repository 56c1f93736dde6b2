"""The display on a run's bus, live: its own node with the credentials and the read-only rights
the run's access table gives it (`hil.run.display_process`), on a hub in this process; the
pages get the warnings as they come, and are told when the run ends."""

from __future__ import annotations

import json
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import pytest
import zenoh
from support.display_recordings import warning
from support.display_server import frames_until, serving
from websockets.sync.client import connect

from hil.display.app import make_app
from hil.display.live import SILENT_S, LiveSource
from hil.run.display_process import DISPLAY, display
from hil.run.participants import PARTICIPANTS, WARNER, access_policy
from rlrws.bus import keys
from rlrws.bus.access import HUB, write_run_credentials
from rlrws.bus.config import BusSettings, free_port, open_session
from rlrws.bus.envelope import Envelope, encode
from rlrws.bus.node import Node, NodeSettings
from rlrws.messages.heartbeat import Heartbeat

RUN_ID = "display-live"


@pytest.fixture
def run(tmp_path: Path) -> Iterator[tuple[BusSettings, dict[str, Path]]]:
    files = write_run_credentials(
        access_policy((*PARTICIPANTS, display(0)), RUN_ID), tmp_path / "creds"
    )
    hub = BusSettings.hub(RUN_ID, free_port()).model_copy(update={"access_file": files[HUB]})
    yield hub, files


def test_the_display_shows_a_live_warning_and_says_when_the_run_ends(
    run: tuple[BusSettings, dict[str, Path]],
) -> None:
    hub, files = run
    heard: list[bytes] = []
    router = open_session(hub)  # the hub, a session of its own: it outlives the rig's node
    rig = Node(NodeSettings(name="rig", bus=hub.connecting(credentials_file=files["rig"])))
    rig.subscribe(keys.WARNER_WARNING, lambda payload, _meta: heard.append(payload))
    rig_thread = threading.Thread(target=rig.run, daemon=True)
    rig_thread.start()
    source = LiveSource(
        NodeSettings(name=DISPLAY, bus=hub.connecting(credentials_file=files[DISPLAY]))
    )
    warner = Node(NodeSettings(name=WARNER, bus=hub.connecting(credentials_file=files[WARNER])))
    warner.start()
    put = warner.publisher(keys.WARNER_WARNING)
    try:
        with serving(make_app(source)) as port, connect(f"ws://127.0.0.1:{port}/ws") as ws:
            frames_until(ws, lambda f: f["type"] == "run" and f["state"] == "connected")
            put.put(warning(1.0, 42.0).to_json_bytes(), created_s=1.0)
            frames = frames_until(ws, lambda f: f["type"] == "warning")
            assert frames[-1]["value"] == 42.0 and frames[-1]["driving"]
            assert {"type": "run", "state": "live", "text": "live"} in frames

            # read-only: what the display's user puts on a data key never reaches anyone, even
            # named as the warner's (the hub refuses it; the names check would not)
            with _session(hub, files[DISPLAY]) as forger:
                forger.put(
                    keys.full_key(hub.prefix, keys.WARNER_WARNING),
                    warning(2.0, 99.0).to_json_bytes(),
                    attachment=_envelope(WARNER),  # claims to be the warner
                )
            put.put(warning(3.0, 43.0).to_json_bytes(), created_s=3.0)
            frames = frames_until(ws, lambda f: f["type"] == "warning" and f["t_s"] == 3.0)
            assert [f["value"] for f in frames if f["type"] == "warning"] == [43.0]
            assert [json.loads(p)["value"] for p in heard] == [42.0, 43.0]

            rig.stop()  # the rig stops: its last heartbeat says so
            rig_thread.join(5.0)
            frames_until(ws, lambda f: f["type"] == "run" and f["state"] == "ended")
    finally:
        warner.close()
        rig.stop()
        rig_thread.join(5.0)
        router.close()


def _session(hub: BusSettings, credentials: Path) -> zenoh.Session:
    session = open_session(hub.connecting(credentials_file=credentials))
    time.sleep(0.2)  # let the session's declarations reach the hub (not a pass condition)
    return session


def _envelope(publisher: str) -> bytes:
    return encode(Envelope(publisher, 0, 2.0, 2.0))


class Wall:
    def __init__(self) -> None:
        self.now_s = 100.0

    def __call__(self) -> float:
        return self.now_s


def _beat(source: LiveSource, name: str, **fields: object) -> None:
    beat = Heartbeat(name=name, **fields).to_json_bytes()  # type: ignore[arg-type]
    source.on_message(beat, Envelope(name, 0, 1.0, 1.0, keys.node_status(name)))


def test_a_killed_and_restarted_warner_is_said_silent_then_starting() -> None:
    """A rig fault's restart kills the warner (no `stopping`) and starts it again: the pages
    are told it is silent once it sent no heartbeat for SILENT_S, then that it is back but
    not ready, then ready."""
    wall = Wall()
    source = LiveSource(NodeSettings(name=DISPLAY), wall_s=wall)
    _beat(source, WARNER, state="ok")
    assert _nodes(source.due_frames()) == [(WARNER, "ok", True)]
    wall.now_s += SILENT_S + 0.5
    assert _nodes(source.due_frames()) == [(WARNER, "silent", False)]
    wall.now_s += 5.0
    assert _nodes(source.due_frames()) == []  # said once
    _beat(source, WARNER, state="ok", ready=False)  # the new process, its core loading
    assert _nodes(source.due_frames()) == [(WARNER, "ok", False)]
    _beat(source, WARNER, state="ok", ready=True)
    assert _nodes(source.due_frames()) == [(WARNER, "ok", True)]


def _nodes(frames: list[dict[str, object]]) -> list[tuple[object, object, object]]:
    return [(f["name"], f["state"], f["ready"]) for f in frames if f["type"] == "node"]
