"""The field ports over loopback: the warner's V2X from a UDP forward (frames bare or in
IEEE 1609.2; signed ones verified as from the bus), rsu-sim's frames sent as UDP datagrams,
and the settings that refuse them in lockstep, with a bad address, or unsigned from the
network."""

from __future__ import annotations

import json
import socket
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from datetime import UTC, datetime, timedelta
from pathlib import Path
from typing import Any

import pytest
from cryptography.hazmat.primitives.asymmetric import ec
from pydantic import ValidationError
from support.one_lane import GEOMETRY

from rlrws.app.main import build
from rlrws.app.settings import WarnerAppSettings
from rlrws.bus import BusSettings, Node, NodeSettings, keys
from rlrws.bus.config import free_port
from rlrws.common.udp import parse_udp_address
from rlrws.dot2.certificates import CURVE, PSID_BSM, PSID_SPAT_MAP, issue
from rlrws.dot2.pki import generate, load_certificate, load_private_key, load_signer
from rlrws.dot2.secured import Signer, wrap_unsecured
from rlrws.j2735 import encode_frame
from rlrws.j2735.examples import rig_spat
from rlrws.j2735.frame import peek_message_id
from rsu_sim.main import build as build_rsu
from rsu_sim.settings import RsuSettings

WAIT_S = 30.0


def _free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
        sock.bind(("127.0.0.1", 0))
        return int(sock.getsockname()[1])


def test_addresses_are_checked_and_real_ports_need_the_wall_clock() -> None:
    assert parse_udp_address("127.0.0.1:47900") == ("127.0.0.1", 47900)
    assert parse_udp_address("[::1]:5") == ("::1", 5)
    for bad in ("localhost:1", "127.0.0.1", "127.0.0.1:0", "127.0.0.1:x"):
        with pytest.raises(ValueError):
            parse_udp_address(bad)
    node = {"name": "rlrws-warner", "time_mode": "lockstep"}
    with pytest.raises(ValidationError, match="v2x_udp.listen .* needs node.time_mode"):
        WarnerAppSettings.model_validate({"node": node, "v2x_udp": {"listen": "127.0.0.1:9"}})
    with pytest.raises(ValidationError, match="not HOST:PORT"):
        WarnerAppSettings.model_validate({"node": {"name": "w"}, "v2x_udp": {"listen": "rsu:1"}})
    with pytest.raises(ValidationError, match="udp_forward sends on the wall clock"):
        RsuSettings.model_validate(
            {"node": node, "geometry_file": "g.json", "udp_forward": "127.0.0.1:9"}
        )


def _counters(warnings: list[dict[str, Any]]) -> dict[str, int]:
    """The warner's counters, as its latest warning says them."""
    return dict(warnings[-1]["counters"]) if warnings else {}


@contextmanager
def _warner(config: dict[str, Any]) -> Iterator[tuple[list[dict[str, Any]], int]]:
    """A warner built from `config` (its node and UDP listener added) running in this
    process beside a hub; yields the warnings it publishes and its UDP port."""
    hub = BusSettings.hub(f"udpport-{free_port()}", free_port())
    rig = Node(NodeSettings(name="rig", bus=hub))
    warnings: list[dict[str, Any]] = []
    rig.subscribe(keys.WARNER_WARNING, lambda p, _m: warnings.append(json.loads(p)))
    port = _free_udp_port()
    settings = WarnerAppSettings.model_validate(
        {
            "node": {"name": "rlrws-warner", "bus": hub.connecting().model_dump()},
            "v2x_udp": {"listen": f"127.0.0.1:{port}"},
            **config,
        }
    )
    node, ports = build(settings)
    threads = [threading.Thread(target=n.run, daemon=True) for n in (rig, node)]
    for thread in threads:
        thread.start()
    try:
        yield warnings, port
    finally:
        node.stop()
        rig.stop()
        for thread in threads:
            thread.join(5.0)
        ports.close()


def test_the_warner_takes_spat_from_a_udp_forward_bare_or_in_1609_2() -> None:
    frame = encode_frame(rig_spat(datetime.now(UTC)))
    with (
        _warner({}) as (warnings, port),
        socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sender,
    ):
        for body in (wrap_unsecured(frame), frame):  # wrapped first: it must decode by itself
            deadline = time.monotonic() + WAIT_S
            before = _counters(warnings).get("v2x.decoded", 0)
            while (
                time.monotonic() < deadline and _counters(warnings).get("v2x.decoded", 0) <= before
            ):
                sender.sendto(body, ("127.0.0.1", port))
                time.sleep(0.1)
            assert _counters(warnings).get("v2x.decoded", 0) > before, warnings[-1:]
        assert _counters(warnings)["v2x_udp.received"] >= 2


@pytest.fixture(scope="module")
def pki(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("pki")
    generate(out, datetime.now(UTC) - timedelta(hours=1), 2)
    return out


def _expired_rsu(pki: Path) -> Signer:
    """An RSU certificate of the same root that expired an hour ago."""
    root = load_certificate(pki / "root.cert")
    key = ec.generate_private_key(CURVE)
    start = datetime.now(UTC) - timedelta(hours=3)
    issuer = (root, load_private_key(pki / "root.key"))
    cert = issue("rsu-expired", key.public_key(), start, 2, psids=(PSID_SPAT_MAP,), issuer=issuer)
    return Signer(cert, key, 0.0)


SECURITY_REASONS = ("wrong_psid", "bad_certificate", "stale", "replay", "unsigned")


def test_signed_frames_on_the_field_port_are_verified_as_from_the_bus(pki: Path) -> None:
    """Valid, wrong-PSID, expired-certificate, stale, replayed and unsigned SPaTs over real
    UDP to a warner requiring signatures: each counted by the shell's verification."""
    rsu = load_signer(pki / "rsu.cert", pki / "rsu.key", 0.0)  # the certificate every time
    expired = _expired_rsu(pki)
    security = {"require_signatures": True, "trust_anchor_files": [str(pki / "root.cert")]}
    with (
        _warner({"security": security}) as (warnings, port),
        socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sender,
    ):
        now = datetime.now(UTC)
        frame = encode_frame(rig_spat(now))
        valid = rsu.sign(frame, PSID_SPAT_MAP, now, 0.0)
        sent = (
            valid,
            valid,  # replayed
            rsu.sign(frame, PSID_BSM, now, 0.0),  # the RSU's certificate allows 0x82 only
            expired.sign(frame, PSID_SPAT_MAP, now, 0.0),
            rsu.sign(frame, PSID_SPAT_MAP, now - timedelta(seconds=10), 0.0),  # stale
            frame,  # unsigned
        )
        for body in sent:
            sender.sendto(body, ("127.0.0.1", port))
        deadline = time.monotonic() + WAIT_S
        while time.monotonic() < deadline and _counters(warnings).get("v2x_udp.received", 0) < 6:
            time.sleep(0.1)
        counters = _counters(warnings)
    assert counters["v2x_udp.received"] == len(sent), counters
    assert counters["v2x.verified"] == 1 and counters["v2x.decoded"] == 1, counters
    assert {r: counters.get(f"v2x.security.{r}") for r in SECURITY_REASONS} == dict.fromkeys(
        SECURITY_REASONS, 1
    )
    assert counters["v2x.rejected"] == len(SECURITY_REASONS)


def test_unsigned_v2x_from_the_network_needs_signatures_or_the_explicit_allowance() -> None:
    node = {"name": "rlrws-warner"}
    field = {"node": node, "v2x_udp": {"listen": "192.168.1.20:47900"}}
    with pytest.raises(ValidationError, match="allow_unsigned_field_port = true"):
        WarnerAppSettings.model_validate(field)
    with pytest.raises(ValidationError, match="v2x_udp.listen '0.0.0.0:47900' takes V2X"):
        WarnerAppSettings.model_validate({**field, "v2x_udp": {"listen": "0.0.0.0:47900"}})
    WarnerAppSettings.model_validate({**field, "allow_unsigned_field_port": True})
    for loopback in ("127.0.0.1:47900", "127.0.0.2:47900", "[::1]:47900"):
        WarnerAppSettings.model_validate({"node": node, "v2x_udp": {"listen": loopback}})


def test_rsu_sim_sends_its_frames_as_udp_datagrams(tmp_path: Path) -> None:
    geometry = tmp_path / "geometry.json"
    geometry.write_text(json.dumps(GEOMETRY.to_json_dict()))
    receiver = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    receiver.bind(("127.0.0.1", 0))
    receiver.settimeout(WAIT_S)
    hub = BusSettings.hub(f"rsuudp-{free_port()}", free_port())
    rig = Node(NodeSettings(name="rig", bus=hub))
    settings = RsuSettings.model_validate(
        {
            "node": {"name": "rsu-sim", "bus": hub.connecting().model_dump()},
            "geometry_file": str(geometry),
            "map_period_s": 0.2,
            "udp_forward": f"127.0.0.1:{receiver.getsockname()[1]}",
        }
    )
    rsu = build_rsu(settings)
    threads = [threading.Thread(target=n.run, daemon=True) for n in (rig, rsu)]
    for thread in threads:
        thread.start()
    try:
        data = receiver.recv(65535)
        assert peek_message_id(data) == 18  # the MAP, bare, one datagram
    finally:
        rsu.stop()
        rig.stop()
        for thread in threads:
            thread.join(5.0)
        receiver.close()
