"""python-can 4.6.1's back2back and notifier tests, unmodified, on the interface `zenoh`.

The test methods are upstream's (`back2back_test.py`, `notifier_test.py`); these subclasses
only choose the interface and channel. They open their buses right after one another and send
at once, with no waiting, so they fail if a bus returned from its constructor before it was
matched with the others.
"""

from __future__ import annotations

import pytest

from . import back2back_test, notifier_test

pytestmark = pytest.mark.timeout(60)


class ZenohBuses:
    """Both buses of a back2back test on one channel of the zenoh interface."""

    INTERFACE_1 = "zenoh"
    CHANNEL_1 = "vehicle"
    INTERFACE_2 = "zenoh"
    CHANNEL_2 = "vehicle"


@pytest.mark.usefixtures("zenoh_can_config")
class TestZenohBack2Back(ZenohBuses, back2back_test.Back2BackTestCase):
    """Upstream's `Back2BackTestCase` on zenoh."""


@pytest.mark.usefixtures("zenoh_can_config")
class TestZenohThreadSafeBus(ZenohBuses, back2back_test.TestThreadSafeBus):
    """Upstream's `TestThreadSafeBus` (concurrent writes, filters) on zenoh."""


@pytest.mark.usefixtures("virtual_is_zenoh")
class TestZenohNotifier(notifier_test.NotifierTest):
    """Upstream's `NotifierTest` with its `virtual` buses being zenoh buses."""


@pytest.mark.usefixtures("virtual_is_zenoh")
class TestZenohAsyncNotifier(notifier_test.AsyncNotifierTest):
    """Upstream's `AsyncNotifierTest` with its `virtual` bus being a zenoh bus."""
