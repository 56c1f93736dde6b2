"""Fixtures of the bus tests: free loopback ports, fresh run ids, a guard on every session."""

from __future__ import annotations

import itertools
import os
from collections.abc import Iterator

import pytest
import zenoh

from rlrws.bus.config import BusSettings, check_loopback_only, free_port

_run_ids = itertools.count()


@pytest.fixture(autouse=True)
def loopback_only_sessions(monkeypatch: pytest.MonkeyPatch) -> Iterator[list[zenoh.Config]]:
    """Assert that every Zenoh session opened in a bus test is loopback-only, no multicast."""
    opened: list[zenoh.Config] = []
    real_open = zenoh.open

    def guarded_open(config: zenoh.Config) -> zenoh.Session:
        check_loopback_only(config)
        opened.append(config)
        return real_open(config)

    monkeypatch.setattr(zenoh, "open", guarded_open)
    yield opened


@pytest.fixture
def hub() -> BusSettings:
    """Hub settings on a free port with a run id no other test uses."""
    return BusSettings.hub(f"t{os.getpid()}-{next(_run_ids)}", free_port())
