from __future__ import annotations

import json
import time
from pathlib import Path

import pytest
import zenoh
from pydantic import BaseModel, ValidationError

from rlrws.bus.config import (
    BusSettings,
    SettingsFileError,
    check_loopback_only,
    load_settings_file,
    open_session,
    zenoh_config,
)
from rlrws.common.settings_file import SettingsPath

REPO = Path(__file__).resolve().parents[3]


def _json(config: zenoh.Config, path: str) -> object:
    return json.loads(config.get_json(path))


@pytest.mark.parametrize(
    "settings",
    [
        BusSettings(),
        BusSettings.hub("r1", 7500),
        BusSettings(endpoints=["tcp/[::1]:7501"], mode="peer"),
        BusSettings.hub("r2", 7502).connecting("peer"),
    ],
)
def test_every_config_is_loopback_without_multicast(settings: BusSettings) -> None:
    config = zenoh_config(settings)
    assert _json(config, "scouting/multicast/enabled") is False
    assert _json(config, "scouting/gossip/enabled") is False
    listen, connect = _json(config, "listen/endpoints"), _json(config, "connect/endpoints")
    assert (listen, connect) == (
        (settings.endpoints, []) if settings.listen else ([], settings.endpoints)
    )
    for endpoint in [*listen, *connect]:
        assert endpoint.startswith(("tcp/127.0.0.1:", "tcp/[::1]:"))
    assert _json(config, "mode") == settings.mode
    assert _json(config, "transport/shared_memory/enabled") is False


@pytest.mark.parametrize(
    "endpoint",
    [
        "tcp/0.0.0.0:7447",
        "tcp/localhost:7447",
        "udp/127.0.0.1:7447",
        "tcp/127.0.0.1",
        "tcp/127.0.0.1:0",
        "tcp/127.0.0.1:70000",
        "tcp/[::]:7447",
        "tcp/10.0.0.1:7447",
    ],
)
def test_non_loopback_endpoints_are_rejected(endpoint: str) -> None:
    with pytest.raises(ValidationError, match="not allowed"):
        BusSettings(endpoints=[endpoint])


def test_settings_reject_bad_fields() -> None:
    with pytest.raises(ValidationError, match="extra"):
        BusSettings(endpoint="tcp/127.0.0.1:1")  # type: ignore[call-arg]
    with pytest.raises(ValidationError, match="run_id"):
        BusSettings(run_id="a/b")
    with pytest.raises(ValidationError, match="client session cannot listen"):
        BusSettings(listen=True)


def test_prefix_is_per_run() -> None:
    assert BusSettings(run_id="abc").prefix == "rlrws/abc"


def test_zenoh_default_config_is_refused() -> None:
    with pytest.raises(ValueError, match="multicast"):
        check_loopback_only(zenoh.Config())


def test_unreachable_hub_is_a_clear_error() -> None:
    from rlrws.bus.config import free_port

    settings = BusSettings(endpoints=[f"tcp/127.0.0.1:{free_port()}"], connect_timeout_s=0.2)
    with pytest.raises(ConnectionError, match="cannot connect to"):
        open_session(settings)


def test_settings_file_errors_name_the_problem(tmp_path: Path) -> None:
    good = tmp_path / "bus.toml"
    good.write_text('run_id = "x"\nendpoints = ["tcp/127.0.0.1:7600"]\n')
    assert load_settings_file(BusSettings, good).endpoints == ["tcp/127.0.0.1:7600"]
    bad = tmp_path / "bus.json"
    bad.write_text('{"run_id": "x", "endpoints": ["tcp/0.0.0.0:1"]}')
    with pytest.raises(SettingsFileError, match="(?s)bus.json.*not allowed"):
        load_settings_file(BusSettings, bad)
    with pytest.raises(SettingsFileError, match="cannot read"):
        load_settings_file(BusSettings, tmp_path / "missing.json")
    broken = tmp_path / "broken.json"
    broken.write_text("{")
    with pytest.raises(SettingsFileError, match="not valid"):
        load_settings_file(BusSettings, broken)


def test_only_the_bus_config_opens_sessions() -> None:
    """Every session of the project is built by rlrws.bus.config (so it is loopback-only)."""
    offenders = []
    for package in ("rlrws", "rsu_sim", "obu_sim", "hil"):
        for path in (REPO / package).rglob("*.py"):
            if path == REPO / "rlrws/bus/config.py":
                continue
            text = path.read_text(encoding="utf-8")
            if "zenoh.open(" in text or "zenoh.Config(" in text:
                offenders.append(str(path.relative_to(REPO)))
    assert offenders == []


class _WithFiles(BaseModel):
    data: SettingsPath
    other: SettingsPath | None = None


def test_relative_paths_in_a_settings_file_are_relative_to_the_file(tmp_path: Path) -> None:
    folder = tmp_path / "run" / "config"
    folder.mkdir(parents=True)
    absolute = tmp_path / "elsewhere.json"
    cfg = folder / "node.toml"
    cfg.write_text(f'data = "geometry.json"\nother = "{absolute}"\n')
    loaded = load_settings_file(_WithFiles, cfg)
    assert loaded.data == folder / "geometry.json"
    assert loaded.other == absolute
    # built in Python there is no settings file: the path stays as given
    assert _WithFiles(data=Path("geometry.json")).data == Path("geometry.json")


def test_sessions_use_the_lowlatency_transport_unless_told_not_to() -> None:
    config = zenoh_config(BusSettings())
    assert _json(config, "transport/unicast/lowlatency") is True
    assert _json(config, "transport/unicast/qos/enabled") is False  # Zenoh requires it off
    plain = zenoh_config(BusSettings(lowlatency=False))
    assert _json(plain, "transport/unicast/lowlatency") is False
    assert _json(plain, "transport/unicast/qos/enabled") is True


def test_a_large_message_through_the_hub_leaves_nothing_in_shared_memory(
    hub: BusSettings,
) -> None:
    """A message over Zenoh's 3 kB shared-memory threshold (a prediction is 29 kB) goes over
    the socket: no segment appears in /dev/shm, where a killed process would leave it."""
    shm = Path("/dev/shm")
    if not shm.is_dir():
        pytest.skip("no /dev/shm on this system: nothing to leave there")
    before = set(shm.glob("*.zenoh"))
    got: list[bytes] = []
    payload = bytes(range(256)) * 120  # 30 kB
    with open_session(hub) as server:
        sub = server.declare_subscriber(
            f"{hub.prefix}/big", lambda s: got.append(s.payload.to_bytes())
        )
        with open_session(hub.connecting()) as client:
            deadline = time.monotonic() + 5.0
            while not got and time.monotonic() < deadline:
                client.put(f"{hub.prefix}/big", payload)
                time.sleep(0.05)
        sub.undeclare()
    assert got and got[0] == payload
    assert set(shm.glob("*.zenoh")) <= before


@pytest.mark.parametrize("client_lowlatency", [True, False])
def test_a_session_without_lowlatency_still_talks_to_the_hub(
    hub: BusSettings, client_lowlatency: bool
) -> None:
    got: list[bytes] = []
    with open_session(hub) as server:
        sub = server.declare_subscriber(
            f"{hub.prefix}/x", lambda s: got.append(s.payload.to_bytes())
        )
        client_settings = hub.connecting().model_copy(update={"lowlatency": client_lowlatency})
        with open_session(client_settings) as client:
            deadline = time.monotonic() + 10
            while not got and time.monotonic() < deadline:
                client.put(f"{hub.prefix}/x", b"hello")
                time.sleep(0.05)
        sub.undeclare()
    assert got and got[0] == b"hello"
