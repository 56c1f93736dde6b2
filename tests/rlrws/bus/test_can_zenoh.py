"""CAN over Zenoh: the frame codec, the python-can plugin across processes, can.logger."""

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
from hypothesis import given
from hypothesis import strategies as st

from rlrws.bus.can_zenoh import (
    CanFrameError,
    ZenohCanBus,
    can_message_from_payload,
    decode_can_frame,
    encode_can_frame,
)
from rlrws.bus.config import BusSettings
from rlrws.bus.envelope import Envelope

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
    from rlrws.bus.config import open_session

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


SENDER = textwrap.dedent(
    """
    import sys, time, can
    endpoint, run_id = sys.argv[1], sys.argv[2]
    with can.Bus(interface="zenoh", channel="vehicle", endpoint=endpoint, run_id=run_id) as bus:
        for i in range(100000):
            bus.send(can.Message(arbitration_id=0x123, data=[i % 256, 0xAB], is_extended_id=False))
            time.sleep(0.02)
    """
)
RECEIVER = textwrap.dedent(
    """
    import sys, can
    endpoint, run_id = sys.argv[1], sys.argv[2]
    with can.Bus(interface="zenoh", channel="vehicle", endpoint=endpoint, run_id=run_id) as bus:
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
    hub_cmd = [sys.executable, "-m", "rlrws.bus.hub", "--run-id", hub.run_id, "--port", port]
    procs.append(subprocess.Popen(hub_cmd))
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
        [sys.executable, "-c", RECEIVER, endpoint, hub.run_id], stdout=subprocess.PIPE
    )
    procs.append(receiver)
    time.sleep(1.0)  # both are subscribed before frames flow
    sender = subprocess.Popen([sys.executable, "-c", SENDER, endpoint, hub.run_id])
    procs.append(sender)
    out, _ = receiver.communicate(timeout=30)
    frames = out.decode().split()
    assert len(frames) == 5
    assert all(f.startswith("123:") and f.endswith("ab") for f in frames)
    counters = [int(f[4:6], 16) for f in frames]
    assert counters == sorted(counters)  # in order, from one sender
    time.sleep(0.3)
    sender.send_signal(signal.SIGTERM)
    logger.send_signal(signal.SIGINT)
    logger.wait(timeout=15)
    lines = [line for line in log_file.read_text().splitlines() if " vehicle " in line]
    assert len(lines) >= 5, (log_file.read_text(), out_file.read_text())
    assert all("123#" in line for line in lines)
