"""The warner on a python-can interface (as in a vehicle): CAN in and the cluster frame out,
a flood read a bounded number of frames a poll."""

from __future__ import annotations

import json
import threading
import time

import can
import pytest

from rlrws.app.canport import CanSettings, PythonCanPort
from rlrws.app.main import build
from rlrws.app.settings import WarnerAppSettings
from rlrws.bus import BusSettings, Envelope, Node, NodeSettings, dbc, keys
from rlrws.bus.config import free_port
from rlrws.common.types import WarningStatus
from rlrws.messages.can_frames import ClusterWarning, VehicleDynamics

WAIT_S = 30.0


def test_vehicle_can_on_a_python_can_interface() -> None:
    hub = BusSettings.hub(f"canport-{free_port()}", free_port())
    rig = Node(NodeSettings(name="rig", bus=hub))
    warnings: list[dict[str, object]] = []

    def on_warning(payload: bytes, _meta: Envelope) -> None:
        warnings.append(json.loads(payload))

    rig.subscribe(keys.WARNER_WARNING, on_warning)
    channel = f"vcan-test-{free_port()}"
    settings = WarnerAppSettings.model_validate(
        {
            "node": {"name": "rlrws-warner", "bus": hub.connecting().model_dump()},
            "can": {"interface": "virtual", "channel": channel},
        }
    )
    vehicle = can.Bus(interface="virtual", channel=channel)
    node, port = build(settings)
    threads = [threading.Thread(target=n.run, daemon=True) for n in (rig, node)]
    for thread in threads:
        thread.start()
    try:
        cluster: list[ClusterWarning] = []
        deadline = time.monotonic() + WAIT_S
        while time.monotonic() < deadline and not (cluster and warnings):
            vehicle.send(dbc.encode(VehicleDynamics(12.0, -0.5, False)))
            while (msg := vehicle.recv(0.0)) is not None:
                frame = dbc.decode(msg)
                if isinstance(frame, ClusterWarning):
                    cluster.append(frame)
            time.sleep(0.02)
        assert cluster, "no RLRWS_WARNING on the vehicle CAN"
        assert cluster[-1].status is WarningStatus.DEGRADED  # no SPaT, no GNSS: never green
        deadline = time.monotonic() + WAIT_S
        while time.monotonic() < deadline and not warnings[-1]["counters"].get("can.decoded"):
            vehicle.send(dbc.encode(VehicleDynamics(12.0, -0.5, False)))
            time.sleep(0.02)
        assert warnings[-1]["counters"]["can.decoded"] > 0
    finally:
        node.stop()
        rig.stop()
        for thread in threads:
            thread.join(5.0)
        port.close()
        vehicle.shutdown()


def test_a_real_can_bus_needs_the_wall_clock() -> None:
    with pytest.raises(ValueError, match="realtime"):
        WarnerAppSettings.model_validate(
            {
                "node": {"name": "w", "time_mode": "lockstep"},
                "can": {"interface": "socketcan", "channel": "vcan0"},
            }
        )


def test_a_can_flood_is_read_a_bounded_number_of_frames_a_poll() -> None:
    channel = f"vcan-flood-{free_port()}"
    settings = CanSettings(interface="virtual", channel=channel, max_frames_per_poll=64)
    node = Node(NodeSettings(name="w", bus=BusSettings.hub(f"canflood-{free_port()}", free_port())))
    got: list[can.Message] = []
    port = PythonCanPort(node, settings, lambda msg, _now_s: got.append(msg))
    vehicle = can.Bus(interface="virtual", channel=channel)
    try:
        for _ in range(150):
            vehicle.send(dbc.encode(VehicleDynamics(12.0, -0.5, False)))
        handled = []
        for _ in range(4):
            port.poll(0.0)
            handled.append(len(got))
        assert handled == [64, 128, 150, 150]
    finally:
        vehicle.shutdown()
        port.close()
        node.close()
