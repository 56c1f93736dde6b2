"""A lockstep run served live to Foxglove (`run_scenario(foxglove_port=...)`): a client of the
Foxglove WebSocket protocol, connected while the run starts, is advertised the channels and
schemas the run's recording ends up with, receives the warning, the SPaT and the GNSS fixes as
the recording holds them, and finds every topic and field `docs/foxglove-layout.json` shows.
A run without a recorder has no live view to give, and says so before anything starts."""

from __future__ import annotations

import json
from collections import Counter
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from mcap.reader import make_reader
from support.foxglove_client import SUBPROTOCOLS, FoxgloveClient, Received
from support.foxglove_schemas import protobuf_message, schema_at, schema_value
from support.lockstep_runs import run_ok

from hil.run.rig import run_scenario
from hil.scenarios import load_scenario
from rlrws.bus.config import free_port

LAYOUT = Path(__file__).resolve().parents[3] / "docs" / "foxglove-layout.json"
WARNING = "/rlrws-warner/warner/warning"
SPAT = "/obu-sim/obu/v2x"  # the SPaT as the OBU hands it to the warner, decoded


@pytest.fixture(scope="module")
def live(tmp_path_factory: pytest.TempPathFactory) -> Iterator[tuple[Received, Path]]:
    """single-red in lockstep with its live view, heard by a client from its start; what the
    client heard and the run's decoded recording."""
    out = tmp_path_factory.mktemp("foxglove") / "single-red"
    port = free_port()
    client = FoxgloveClient(f"ws://127.0.0.1:{port}", connect_within_s=120.0)
    run_ok("single-red", out, foxglove_port=port, decode=True, unaided=False)
    yield client.connected().wait_closed(), out / "recording.mcap"


def _recorded_channels(path: Path) -> dict[str, dict[str, Any]]:
    with path.open("rb") as stream:
        summary = make_reader(stream).get_summary()
    assert summary is not None
    return {
        c.topic: {
            "encoding": c.message_encoding,
            "metadata": dict(c.metadata),
            "schemaName": summary.schemas[c.schema_id].name,
            "schemaEncoding": summary.schemas[c.schema_id].encoding,
            "schema": schema_value(
                summary.schemas[c.schema_id].encoding, summary.schemas[c.schema_id].data
            ),
        }
        for c in summary.channels.values()
    }


def _key(topic: str, log_ns: int, message: Any) -> tuple[str, int, str]:
    """A message as sent or recorded: JSON's whatever its key order, protobuf's bytes."""
    if isinstance(message, bytes):
        return topic, log_ns, message.hex()
    return topic, log_ns, json.dumps(message, sort_keys=True)


@pytest.mark.hil
def test_the_client_is_advertised_the_recordings_channels_and_schemas(
    live: tuple[Received, Path],
) -> None:
    received, recording = live
    assert received.subprotocol in SUBPROTOCOLS
    advertised = {
        topic: {k: c[k] for k in ("encoding", "metadata", "schemaName", "schemaEncoding")}
        | {"schema": schema_value(c["schemaEncoding"], c["schema"])}
        for topic, c in received.latest.items()
    }
    assert advertised == _recorded_channels(recording)


@pytest.mark.hil
def test_the_client_receives_the_warning_the_spat_and_the_fixes_as_recorded(
    live: tuple[Received, Path],
) -> None:
    received, recording = live
    sent = Counter(_key(t, ns, m) for t, msgs in received.messages.items() for ns, m in msgs)
    with recording.open("rb") as stream:
        recorded = Counter(
            _key(
                c.topic,
                m.log_time,
                m.data if c.message_encoding == "protobuf" else json.loads(m.data),
            )
            for _s, c, m in make_reader(stream).iter_messages()
        )
    assert not sent - recorded  # every message sent is one of the recording, as it holds it
    warnings = [m["message"] for _ns, m in received.messages[WARNING]]
    assert any(w["color"] != "none" and w["value"] > 0 for w in warnings)
    spats = [m for _ns, m in received.messages[SPAT] if "SPAT" in m["message"]["value"]]
    assert spats and spats[-1]["message"]["value"]["SPAT"]["intersections"][0]["states"]
    fix, fix_messages = received.latest["/fix/ego"], received.messages["/fix/ego"]
    schema = schema_value(fix["schemaEncoding"], fix["schema"])
    fixes = [protobuf_message(fix["schemaName"], schema, m) for _ns, m in fix_messages]
    assert fixes and all(f.frame_id == "ego" and -90 <= f.latitude <= 90 for f in fixes)


def _layout_paths(layout: dict[str, Any]) -> list[str]:
    """Every message path the layout's panels plot ("topic.field.field")."""
    return [
        path["value"]
        for config in layout["configById"].values()
        for path in config.get("paths", [])
    ]


def _resolves(message: Any, fields: list[str]) -> bool:
    for name in fields:
        if not isinstance(message, dict) or name not in message:
            return False
        message = message[name]
    return True


@pytest.mark.hil
def test_the_layouts_topics_and_fields_are_live(live: tuple[Received, Path]) -> None:
    received, _ = live
    layout = json.loads(LAYOUT.read_text())
    paths = _layout_paths(layout)
    assert paths
    for path in paths:  # declared in the live schema, and in the messages sent
        topic, *fields = path.split(".")
        assert topic in received.latest, f"{path}: no live topic {topic}"
        node = schema_at(json.loads(received.latest[topic]["schema"]), fields)
        assert node["type"] in ("number", "integer", "string"), path
        assert any(_resolves(m, fields) for _ns, m in received.messages.get(topic, [])), path
    fix_topics = {layout["configById"]["map!rlrws"]["followTopic"]}
    fix_topics |= set(layout["configById"]["map!rlrws"]["topicColors"])
    for topic in fix_topics:
        assert received.latest[topic]["schemaName"] == "foxglove.LocationFix"


@pytest.mark.parametrize("options", [{"record": False}, {"warner": "none"}])
def test_a_run_without_a_recorder_refuses_a_live_view(
    options: dict[str, Any], tmp_path: Path
) -> None:
    kwargs: dict[str, Any] = {"warner": "rlrws", **options}
    with pytest.raises(ValueError, match="live view in Foxglove is the recorder's"):
        run_scenario(
            load_scenario("single-red"),
            driver=None,
            mode="lockstep",
            seed=None,
            out_dir=tmp_path / "run",
            foxglove_port=free_port(),
            **kwargs,
        )
    assert not (tmp_path / "run").exists()  # refused before anything was written
