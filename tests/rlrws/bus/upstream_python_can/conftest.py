"""Fixtures that run python-can's copied tests on the zenoh interface (see README.md)."""

from __future__ import annotations

import json
from collections.abc import Iterator

import can
import pytest

from rlrws.bus.config import BusSettings, open_session

collect_ignore = ["back2back_test.py", "notifier_test.py"]
"""The copies run only through their zenoh subclasses in test_zenoh_interface.py."""


@pytest.fixture
def zenoh_can_config(hub: BusSettings, monkeypatch: pytest.MonkeyPatch) -> Iterator[BusSettings]:
    """A hub on 127.0.0.1 with a fresh run, and python-can configured to reach it: every
    `can.Bus(...)` of the test gets `endpoint` and `run_id` from `CAN_CONFIG`."""
    session = open_session(hub)
    bus_kwargs = {"endpoint": hub.endpoints[0], "run_id": hub.run_id}
    monkeypatch.setenv("CAN_CONFIG", json.dumps(bus_kwargs))
    yield hub
    session.close()


@pytest.fixture
def virtual_is_zenoh(zenoh_can_config: BusSettings, monkeypatch: pytest.MonkeyPatch) -> None:
    """Point python-can's interface name `virtual` at the zenoh plugin for the test."""
    monkeypatch.setitem(can.interfaces.BACKENDS, "virtual", ("rlrws.bus.can_zenoh", "ZenohCanBus"))
