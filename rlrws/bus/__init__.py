"""The bus shared by every process: Zenoh config, envelopes, keys, clocks, node runtime,
link emulation, lockstep coordination, CAN over Zenoh and the recorder."""

from rlrws.bus.clock import Clock, SimClock, WallClock
from rlrws.bus.config import BusSettings, check_loopback_only, open_session, zenoh_config
from rlrws.bus.envelope import Envelope, EnvelopeError
from rlrws.bus.link import GilbertElliott, LinkEmulator, LinkSettings
from rlrws.bus.node import Backlog, Drops, Node, NodeSettings, Publisher

__all__ = [
    "Backlog",
    "BusSettings",
    "Clock",
    "Drops",
    "Envelope",
    "EnvelopeError",
    "GilbertElliott",
    "LinkEmulator",
    "LinkSettings",
    "Node",
    "NodeSettings",
    "Publisher",
    "SimClock",
    "WallClock",
    "check_loopback_only",
    "open_session",
    "zenoh_config",
]
