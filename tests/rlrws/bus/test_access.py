"""The bus's authentication and access control, on a real hub in this process.

A small run: the rig publishes `truth/signal`, rsu-sim reads it and writes `v2x/air`, obu-sim
reads that and writes `obu/gnss`, the warner reads `obu/gnss`. Every assertion about what
arrives waits for a probe that must arrive first on the same session, so what did not arrive
was refused, not late.
"""

from __future__ import annotations

import signal
import stat
import subprocess
import sys
import threading
import time
from collections.abc import Callable
from pathlib import Path

import pytest
import zenoh

from rlrws.bus import keys
from rlrws.bus.access import (
    HUB,
    AccessPolicy,
    CredentialsError,
    UserAccess,
    Writers,
    acl_config,
    load_credentials,
    write_run_credentials,
)
from rlrws.bus.config import BusSettings, open_session
from rlrws.bus.envelope import Envelope, encode
from rlrws.bus.hub import refusals
from rlrws.bus.node import Node, NodeSettings

WAIT_S = 30.0


def policy(run_id: str) -> AccessPolicy:
    return AccessPolicy(
        run_id=run_id,
        users={
            "rig": UserAccess(
                publishes=(keys.TRUTH_SIGNAL,),
                subscribes=(keys.NODE_STATUS_ALL,),
                watches=(keys.NODE_ALIVE_ALL,),
            ),
            "rsu-sim": UserAccess(publishes=(keys.V2X_AIR,), subscribes=(keys.TRUTH_SIGNAL,)),
            "obu-sim": UserAccess(publishes=(keys.OBU_GNSS,), subscribes=(keys.V2X_AIR,)),
            "rlrws-warner": UserAccess(subscribes=(keys.OBU_GNSS,)),
        },
        clock="rig",
    )


@pytest.fixture
def run(hub: BusSettings, tmp_path: Path) -> tuple[BusSettings, dict[str, Path]]:
    files = write_run_credentials(policy(hub.run_id), tmp_path / "creds")
    return hub.model_copy(update={"access_file": files[HUB]}), files


def wait_until(what: str, cond: Callable[[], bool]) -> None:
    deadline = time.monotonic() + WAIT_S
    while not cond():
        if time.monotonic() > deadline:
            pytest.fail(f"timed out waiting for {what}")
        time.sleep(0.01)


def client(hub: BusSettings, files: dict[str, Path], user: str) -> zenoh.Session:
    return open_session(hub.connecting(credentials_file=files[user]))


def full(hub: BusSettings, suffix: str) -> str:
    return keys.full_key(hub.prefix, suffix)


def test_credentials_are_private_fresh_and_never_reused(tmp_path: Path) -> None:
    files = write_run_credentials(policy("r1"), tmp_path / "a")
    again = write_run_credentials(policy("r1"), tmp_path / "b")
    assert stat.S_IMODE((tmp_path / "a").stat().st_mode) == 0o700
    for path in files.values():
        assert stat.S_IMODE(path.stat().st_mode) == 0o600
    assert stat.S_IMODE((tmp_path / "a" / "dictionary.txt").stat().st_mode) == 0o600
    assert (
        load_credentials(files["obu-sim"]).password != load_credentials(again["obu-sim"]).password
    )
    assert "password" not in repr(load_credentials(files["obu-sim"]))
    with pytest.raises(FileExistsError):
        write_run_credentials(policy("r1"), tmp_path / "a")
    files["rsu-sim"].chmod(0o644)
    with pytest.raises(CredentialsError, match="readable by others"):
        load_credentials(files["rsu-sim"])


def test_the_acl_lets_each_user_put_only_on_its_keys() -> None:
    acl = acl_config(policy("r1"))
    assert acl["default_permission"] == "deny"
    puts = {
        r["id"].rsplit("-", 1)[0]: r["key_exprs"]
        for r in acl["rules"]
        if r["messages"] == ["put"] and r["flows"] == ["ingress"]
    }
    assert puts["obu-sim"] == [
        "rlrws/r1/@clock/ack/obu-sim",
        "rlrws/r1/node/obu-sim/status",
        "rlrws/r1/obu/gnss",
    ]
    assert "rlrws/r1/@clock/grant" in puts["rig"]
    assert not any("grant" in k for user, ks in puts.items() if user != "rig" for k in ks)


def test_writers_bind_each_key_to_who_may_put_on_it() -> None:
    writers = Writers(policy("r1").writers())
    assert writers.allows(keys.OBU_GNSS, "obu-sim")
    assert not writers.allows(keys.OBU_GNSS, "rsu-sim")
    assert not writers.allows("unknown/key", "obu-sim")
    assert writers.allows(keys.node_status("rsu-sim"), "rsu-sim")
    assert not writers.allows(keys.node_status("rsu-sim"), "obu-sim")
    assert writers.allows(keys.clock_ack("obu-sim"), "obu-sim")
    assert not writers.allows(keys.clock_ack("obu-sim"), "rig")
    assert writers.allows(keys.clock_grant("obu-sim"), "rig")
    assert not writers.allows(keys.CLOCK_GRANT, "obu-sim")


def test_no_credentials_wrong_ones_or_a_stolen_name_cannot_connect(
    run: tuple[BusSettings, dict[str, Path]], tmp_path: Path
) -> None:
    hub, files = run
    with Node(NodeSettings(name="rig", bus=hub)):
        quick = hub.connecting().model_copy(update={"connect_timeout_s": 1.0})
        with pytest.raises(ConnectionError, match="unauthenticated"):
            open_session(quick)
        other = write_run_credentials(policy(hub.run_id), tmp_path / "other-run")
        with pytest.raises(ConnectionError, match="as 'obu-sim'"):
            open_session(quick.model_copy(update={"credentials_file": other["obu-sim"]}))
        with pytest.raises(ConnectionError, match="a node authenticates as its own name"):
            Node(
                NodeSettings(name="rsu-sim", bus=hub.connecting(credentials_file=files["obu-sim"]))
            )


def test_a_user_cannot_put_on_or_hear_keys_it_does_not_own(
    run: tuple[BusSettings, dict[str, Path]],
) -> None:
    hub, files = run
    with Node(NodeSettings(name="rig", bus=hub)):
        got: set[tuple[str, str, bytes]] = set()
        listeners = {u: client(hub, files, u) for u in ("rsu-sim", "obu-sim", "rlrws-warner")}
        try:
            for user, session in listeners.items():  # each tries every key of the run
                for key in (keys.TRUTH_SIGNAL, keys.V2X_AIR, keys.OBU_GNSS, "**"):
                    session.declare_subscriber(
                        full(hub, key),
                        lambda s, user=user: got.add(
                            (user, str(s.key_expr).split("/", 2)[2], s.payload.to_bytes())
                        ),
                    )
            obu, rsu = listeners["obu-sim"], listeners["rsu-sim"]
            time.sleep(0.3)  # let the declarations reach the hub
            obu.put(full(hub, keys.V2X_AIR), b"obu-sim")  # a forged SPaT on the air
            obu.put(full(hub, keys.TRUTH_SIGNAL), b"obu-sim")  # a forged truth
            obu.put(full(hub, keys.OBU_GNSS), b"obu-sim")
            rsu.put(full(hub, keys.V2X_AIR), b"rsu-sim")
            wait_until(
                "obu/gnss at the warner", lambda: ("rlrws-warner", keys.OBU_GNSS, b"obu-sim") in got
            )
            wait_until("v2x/air at obu-sim", lambda: ("obu-sim", keys.V2X_AIR, b"rsu-sim") in got)
        finally:
            for session in listeners.values():
                session.close()
    # a session hears its own puts locally (the hub is not asked): leave those out
    heard = {(user, key, by) for user, key, by in got if by.decode() != user}
    assert heard == {
        ("obu-sim", keys.V2X_AIR, b"rsu-sim"),
        ("rlrws-warner", keys.OBU_GNSS, b"obu-sim"),
    }


def test_a_sample_naming_another_publisher_is_dropped_and_counted(
    run: tuple[BusSettings, dict[str, Path]],
) -> None:
    hub, files = run
    with Node(NodeSettings(name="rig", bus=hub)):
        warner = Node(
            NodeSettings(
                name="rlrws-warner", bus=hub.connecting(credentials_file=files["rlrws-warner"])
            )
        )
        heard: list[str] = []
        warner.subscribe(keys.OBU_GNSS, lambda _p, env: heard.append(env.publisher))
        thread = threading.Thread(target=warner.run, daemon=True)
        thread.start()
        obu = client(hub, files, "obu-sim")
        try:
            time.sleep(0.3)
            for name in ("rsu-sim", "obu-sim"):  # obu-sim on its own key, claiming rsu-sim first
                obu.put(
                    full(hub, keys.OBU_GNSS),
                    b"fix",
                    attachment=encode(Envelope(name, 0, 1.0, 1.0)),
                )
            wait_until("the real fix", lambda: heard == ["obu-sim"])
        finally:
            obu.close()
            warner.stop()
            thread.join(5.0)
    assert warner.counters["impostor"] == 1


def test_refusals_counts_refused_handshakes_and_denials_not_cached_permissions() -> None:
    log = [
        "\x1b[2m2026\x1b[0m DEBUG acc-0 ThreadId(05) zenoh_transport::unicast::establishment::"
        "accept: UsrPwd extension - Recv InitSyn. Expected extension. at usrpwd.rs:380.",
        "DEBUG acc-0 ThreadId(05) accept: UsrPwd extension - Recv OpenSyn. Invalid password.",
        "TRACE rx-1 ThreadId(10) access_control: ACL (ingress): caching permissions for `x` ...",
        "TRACE rx-1 ThreadId(10) access_control: z on U is unauthorized to Query (ingress) on x",
        "TRACE rx-1 ThreadId(10) access_control: z on U is authorized to Put (ingress) on x",
        "TRACE rx-1 ThreadId(10) access_control: z on U is unauthorized to Declare Subscriber "
        "(ingress) on x/**",
        "TRACE rx-0 ThreadId(09) access_control: z on U is unauthorized to Put (ingress) on x/b",
        "TRACE rx-0 ThreadId(09) access_control: Using cached result: z is unauthorized to Put "
        "(ingress) on x/b",
        "TRACE rx-0 ThreadId(09) access_control: z on U is authorized to Put (egress) on x/a",
    ]
    assert refusals(log) == {"auth_failed": 2, "acl_denied": 3}


@pytest.mark.processes
def test_the_hub_process_logs_what_it_refused(hub: BusSettings, tmp_path: Path) -> None:
    """`python -m rlrws.bus.hub --access FILE --log-denials`: a client without credentials is
    refused at the handshake, a put on a key its user does not own is denied; both are
    counted in the hub's log."""
    files = write_run_credentials(policy(hub.run_id), tmp_path / "creds")
    port = hub.endpoints[0].rsplit(":", 1)[1]
    log_path = tmp_path / "hub.log"
    with log_path.open("wb") as log:
        proc = subprocess.Popen(
            [sys.executable, "-m", "rlrws.bus.hub", "--run-id", hub.run_id, "--port", port]
            + ["--access", str(files[HUB]), "--log-denials"],
            stdout=log,
            stderr=subprocess.STDOUT,
        )
    try:
        rsu = client(hub, files, "rsu-sim")  # once it is in, the hub listens
        quick = hub.connecting().model_copy(update={"connect_timeout_s": 1.0})
        with pytest.raises(ConnectionError):
            open_session(quick)
        obu = client(hub, files, "obu-sim")
        for _ in range(3):
            obu.put(full(hub, keys.TRUTH_SIGNAL), b"forged")
        obu.close()
        rsu.close()
    finally:
        proc.send_signal(signal.SIGTERM)
        assert proc.wait(10) == 0
    counted = refusals(log_path.read_text(errors="replace").splitlines())
    assert counted["auth_failed"] >= 1  # Zenoh retries within the timeout: one or more
    assert counted["acl_denied"] == 3


def test_the_hub_wants_an_access_file_or_an_explicit_no_auth() -> None:
    result = subprocess.run(
        [sys.executable, "-m", "rlrws.bus.hub", "--run-id", "x"], capture_output=True, text=True
    )
    assert result.returncode == 2
    assert "--access" in result.stderr and "--no-auth" in result.stderr
