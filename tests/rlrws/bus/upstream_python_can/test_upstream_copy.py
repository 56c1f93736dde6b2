"""The copies are upstream's files of the installed python-can, and run on the zenoh plugin."""

from __future__ import annotations

import hashlib
import tomllib
from pathlib import Path

import can
import pytest

from rlrws.bus.can_zenoh import ZenohCanBus

HERE = Path(__file__).parent
UPSTREAM = tomllib.loads((HERE / "UPSTREAM.toml").read_text(encoding="utf-8"))


def _git_blob_id(data: bytes) -> str:
    return hashlib.sha1(b"blob %d\0" % len(data) + data).hexdigest()


def test_the_copies_come_from_the_installed_python_can() -> None:
    assert can.__version__ == UPSTREAM["version"]


@pytest.mark.parametrize("name", sorted(UPSTREAM["files"]))
def test_each_copy_is_byte_identical_to_upstream(name: str) -> None:
    assert _git_blob_id((HERE / name).read_bytes()) == UPSTREAM["files"][name]["git_blob"]


@pytest.mark.usefixtures("virtual_is_zenoh")
def test_the_notifier_tests_get_zenoh_buses() -> None:
    with can.Bus(0, interface="virtual") as bus:
        assert isinstance(bus, ZenohCanBus)
