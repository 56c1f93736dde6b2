"""CAN over Zenoh: the frame codec, the python-can plugin (checks, echo, handshake), across
processes, can.logger."""

from __future__ import annotations

import contextlib
import signal
import subprocess
import sys
import textwrap
import time
from collections.abc import Iterator
from pathlib import Path

import can
import pytest
import zenoh
from hypothesis import given
from hypothesis import strategies as st

from rlrws.bus import keys
from rlrws.bus.access import HUB, AccessPolicy, UserAccess, write_run_credentials
from rlrws.bus.can_zenoh import (
    CanFrameError,
    ZenohCanBus,
    can_message_from_payload,
    decode_can_frame,
    encode_can_frame,
)
from rlrws.bus.config import BusSettings, open_session
from rlrws.bus.envelope import Envelope, encode_batch

pytestmark = [pytest.mark.timeout(60), pytest.mark.processes]


@pytest.mark.parametrize(
    "msg",
    [
        can.Message(arbitration_id=0x123, data=[1, 2, 3], is_extended_id=False, timestamp=1.5),
        can.Message(arbitration_id=0x1ABCDEF0, data=bytes(8), is_extended_id=True),
        can.Message(arbitration_id=0x7FF, is_extended_id=False, is_remote_frame=True, dlc=4),
        can.Message(arbitration_id=0x10, data=bytes(range(64)), is_fd=True, bitrate_switch=True),
    ],
)
def test_frame_round_trip(msg: can.Message) -> None:
    back = decode_can_frame(encode_can_frame(msg))
    assert back.equals(msg, timestamp_delta=0.0)


def test_bad_frames_are_named() -> None:
    good = encode_can_frame(can.Message(arbitration_id=0x123, data=[1], is_extended_id=False))
    with pytest.raises(CanFrameError, match="shorter"):
        decode_can_frame(b"\x01")
    with pytest.raises(CanFrameError, match="version"):
        decode_can_frame(b"\x09" + good[1:])
    with pytest.raises(CanFrameError, match="invalid CAN frame"):
        decode_can_frame(good + bytes(8))  # 9 data bytes on classic CAN


@given(st.binary(max_size=40))
def test_garbage_frames_only_raise_can_frame_error(data: bytes) -> None:
    with contextlib.suppress(CanFrameError):
        decode_can_frame(data)


def test_node_helper_stamps_the_delivery_time() -> None:
    payload = encode_can_frame(can.Message(arbitration_id=0x42, data=[7], is_extended_id=False))
    msg = can_message_from_payload(payload, Envelope("obu", 3, 1.0, 1.005, "can/vehicle"))
    assert (msg.timestamp, msg.channel, msg.is_rx, list(msg.data)) == (1.005, "vehicle", True, [7])


def test_plugin_resolves_through_the_entry_point(hub: BusSettings) -> None:
    session = open_session(hub)
    try:
        endpoint = hub.endpoints[0]
        with can.Bus(
            interface="zenoh", channel="vehicle", endpoint=endpoint, run_id=hub.run_id
        ) as bus:
            assert isinstance(bus, ZenohCanBus)
        with pytest.raises(can.CanInitializationError, match="not allowed"):
            can.Bus(interface="zenoh", channel="vehicle", endpoint="tcp/0.0.0.0:7447")
    finally:
        session.close()


@pytest.fixture
def hub_session(hub: BusSettings) -> Iterator[zenoh.Session]:
    """The hub's router session on 127.0.0.1, in this process."""
    session = open_session(hub)
    yield session
    session.close()


def open_bus(hub: BusSettings, channel: object = "vehicle", **kwargs: object) -> ZenohCanBus:
    return ZenohCanBus(channel, endpoint=hub.endpoints[0], run_id=hub.run_id, **kwargs)


@pytest.mark.parametrize(
    "msg",
    [
        can.Message(arbitration_id=0x7FF, is_remote_frame=True, is_fd=True),
        can.Message(arbitration_id=1 << 29, is_extended_id=True),
        can.Message(arbitration_id=1 << 32, is_extended_id=True),
        can.Message(arbitration_id=0x800, is_extended_id=False),
        can.Message(arbitration_id=0x10, data=bytes(9)),
    ],
)
@pytest.mark.usefixtures("hub_session")
def test_invalid_frames_fail_at_send(hub: BusSettings, msg: can.Message) -> None:
    with open_bus(hub) as sender, open_bus(hub) as receiver:
        with pytest.raises(can.CanOperationError, match="invalid frame"):
            sender.send(msg)
        assert receiver.recv(0.05) is None


@pytest.mark.usefixtures("hub_session")
def test_the_bus_carries_fd_and_keeps_its_channel_as_given(hub: BusSettings) -> None:
    with open_bus(hub, 0) as bus0, open_bus(hub, 0, receive_own_messages=True) as own:
        assert bus0.protocol is can.CanProtocol.CAN_FD
        fd = can.Message(arbitration_id=0x10, data=bytes(range(64)), is_fd=True, channel=0)
        own.send(fd)
        echo, received = own.recv(1), bus0.recv(1)
        assert (echo.channel, echo.is_rx) == (0, False)  # python-can's convention
        assert (received.channel, received.is_rx) == (0, True)
        assert received.equals(fd, timestamp_delta=None) and echo is not fd
        assert own.recv(0.05) is None  # the echo once, not again through Zenoh


def _frame(i: int) -> bytes:
    return encode_can_frame(can.Message(arbitration_id=0x100 + i, data=[i], is_extended_id=False))


def test_a_lockstep_nodes_batch_of_frames_arrives_as_its_frames_or_not_at_all(
    hub: BusSettings, hub_session: zenoh.Session
) -> None:
    """A python-can tool on a lockstep run hears a node's batch as the frames it holds, in
    order; a batch with a bad frame is one malformed sample and no frame."""
    key = f"{hub.prefix}/{keys.can('vehicle')}"
    envelopes = [Envelope("obu-sim", i, 0.02 * i, 0.02 * i) for i in range(3)]
    bad = encode_batch(envelopes, [_frame(0), b"\x09junk", _frame(2)])
    good = encode_batch(envelopes, [_frame(i) for i in range(3)])
    with open_bus(hub) as bus:
        time.sleep(0.3)  # the bus's subscription reaches the hub
        hub_session.put(key, bad[1], attachment=bad[0])
        hub_session.put(key, good[1], attachment=good[0])
        got = [bus.recv(5.0) for _ in range(3)]
        assert [m.arbitration_id for m in got if m is not None] == [0x100, 0x101, 0x102]
        assert bus.recv(0.2) is None
        assert bus.malformed == 1


@pytest.mark.usefixtures("hub_session")
def test_a_frame_sent_right_after_opening_reaches_every_bus(hub: BusSettings) -> None:
    for i in range(20):
        with open_bus(hub, f"c{i}") as first, open_bus(hub, f"c{i}") as second:
            sender, receiver = (first, second) if i % 2 else (second, first)
            sender.send(can.Message(arbitration_id=i, is_extended_id=False))
            got = receiver.recv(1)
            assert got is not None and got.arbitration_id == i


def test_a_bus_that_does_not_answer_the_handshake_fails_the_open(
    hub: BusSettings, hub_session: zenoh.Session
) -> None:
    ready_key = keys.full_key(hub.prefix, keys.can_ready("vehicle"))
    held: list[zenoh.Query] = []  # a query is answered in full once dropped: hold it, mute
    mute = hub_session.declare_queryable(ready_key, held.append)
    try:
        with pytest.raises(can.CanInitializationError, match="did not all answer the handshake"):
            open_bus(hub, connect_timeout_s=0.5)
    finally:
        mute.undeclare()


SENDER = textwrap.dedent(
    """
    import sys, time, can
    endpoint, run_id, creds = sys.argv[1], sys.argv[2], sys.argv[3]
    with can.Bus(
        interface="zenoh",
        channel="vehicle",
        endpoint=endpoint,
        run_id=run_id,
        credentials_file=creds,
    ) as bus:
        for i in range(100000):
            bus.send(can.Message(arbitration_id=0x123, data=[i % 256, 0xAB], is_extended_id=False))
            time.sleep(0.02)
    """
)
TOOLS = ("logger", "receiver", "sender")
"""The python-can processes of the test, each a user of the hub's access control."""
RECEIVER = textwrap.dedent(
    """
    import sys, can
    endpoint, run_id, creds = sys.argv[1], sys.argv[2], sys.argv[3]
    with can.Bus(
        interface="zenoh",
        channel="vehicle",
        endpoint=endpoint,
        run_id=run_id,
        credentials_file=creds,
    ) as bus:
        print("open", flush=True)
        got = [bus.recv(10) for _ in range(5)]
    print(" ".join(f"{m.arbitration_id:x}:{m.data.hex()}" for m in got if m is not None))
    """
)


@pytest.fixture
def procs() -> Iterator[list[subprocess.Popen[bytes]]]:
    started: list[subprocess.Popen[bytes]] = []
    yield started
    for proc in started:
        if proc.poll() is None:
            proc.kill()
            proc.wait()


def test_two_processes_exchange_frames_and_can_logger_records_them(
    tmp_path: Path, hub: BusSettings, procs: list[subprocess.Popen[bytes]]
) -> None:
    endpoint, port = hub.endpoints[0], hub.endpoints[0].rsplit(":", 1)[1]
    tools = UserAccess(publishes=(keys.can("vehicle"),), subscribes=(keys.can("vehicle"),))
    policy = AccessPolicy(run_id=hub.run_id, users=dict.fromkeys(TOOLS, tools))
    creds = write_run_credentials(policy, tmp_path / "creds")
    hub_cmd = [sys.executable, "-m", "rlrws.bus.hub", "--run-id", hub.run_id, "--port", port]
    procs.append(subprocess.Popen([*hub_cmd, "--access", str(creds[HUB])]))
    time.sleep(0.5)
    log_file = tmp_path / "vehicle.log"
    logger_cmd = [
        sys.executable,
        "-m",
        "can.logger",
        "-i",
        "zenoh",
        "-c",
        "vehicle",
        "--bus-kwargs",
        f"endpoint={endpoint}",
        f"run_id={hub.run_id}",
        f"credentials_file={creds['logger']}",
        "-f",
        str(log_file),
    ]
    out_file = tmp_path / "logger.out"  # a file, not a pipe: a full pipe would block it
    with out_file.open("wb") as out:
        # python-can's logger stops on KeyboardInterrupt only; a test run started in the
        # background inherits SIGINT ignored, and Python then installs no handler for it.
        logger = subprocess.Popen(
            logger_cmd,
            stdout=out,
            stderr=subprocess.STDOUT,
            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
        )
    procs.append(logger)
    deadline = time.monotonic() + 30
    while "Connected to" not in out_file.read_text() and time.monotonic() < deadline:
        time.sleep(0.05)  # python-can prints it once the bus is open
    assert "Connected to" in out_file.read_text(), out_file.read_text()
    receiver = subprocess.Popen(
        [sys.executable, "-c", RECEIVER, endpoint, hub.run_id, str(creds["receiver"])],
        stdout=subprocess.PIPE,
    )
    procs.append(receiver)
    assert receiver.stdout is not None
    assert receiver.stdout.readline() == b"open\n"  # its bus is open, hence matched
    sender = subprocess.Popen(
        [sys.executable, "-c", SENDER, endpoint, hub.run_id, str(creds["sender"])]
    )
    procs.append(sender)
    out, _ = receiver.communicate(timeout=30)
    frames = out.decode().split()
    # the sender's first frames, sent as soon as its bus is open: none lost, in order
    assert frames == [f"123:{i:02x}ab" for i in range(5)]
    time.sleep(0.3)
    sender.send_signal(signal.SIGTERM)
    logger.send_signal(signal.SIGINT)
    logger.wait(timeout=15)
    lines = [line for line in log_file.read_text().splitlines() if " vehicle " in line]
    assert len(lines) >= 5, (log_file.read_text(), out_file.read_text())
    assert all("123#" in line for line in lines)
    assert "123#00AB" in lines[0]  # the logger, open before the sender, got its first frame
