"""`rlrws-hil run --can-tool NAME`: a python-can tool reads a running rig's vehicle CAN with
credentials of its own and read rights only."""

from __future__ import annotations

import threading
import time
from pathlib import Path

import can
import pytest

from hil.cli.run import can_tool_commands
from hil.run.participants import PARTICIPANTS, VEHICLE_CAN, access_policy
from hil.run.rig import run_scenario
from hil.scenarios import load_scenario


def test_a_run_tool_may_read_the_vehicle_can_and_put_nothing() -> None:
    policy = access_policy(PARTICIPANTS, "r", can_readers=("logger",))
    assert policy.users["logger"].subscribes == (VEHICLE_CAN,)
    assert policy.users["logger"].publishes == ()
    with pytest.raises(ValueError, match="a process of the run"):
        access_policy(PARTICIPANTS, "r", can_readers=("rsu-sim",))


def test_the_printed_commands_name_the_bus_and_the_tools_credentials() -> None:
    logger, viewer = can_tool_commands("tcp/127.0.0.1:7000", "run-1", Path("/c/logger.json"))
    bus = "-i zenoh -c vehicle --bus-kwargs endpoint=tcp/127.0.0.1:7000 run_id=run-1 "
    assert logger.startswith(f"python -m can.logger {bus}credentials_file=/c/logger.json")
    assert viewer == f"python -m can.viewer {bus}credentials_file=/c/logger.json"


class Tool:
    """What `python -m can.logger` does with the printed arguments, in a thread: a zenoh
    python-can bus with the tool's credentials, every frame it hears counted."""

    def __init__(self) -> None:
        self.frames: list[can.Message] = []
        self.stop = threading.Event()
        self.thread: threading.Thread | None = None

    def attach(self, endpoint: str, run_id: str, files: dict[str, Path]) -> None:
        kwargs = {"endpoint": endpoint, "run_id": run_id, "credentials_file": str(files["logger"])}
        self.thread = threading.Thread(target=self._listen, args=(kwargs,), daemon=True)
        self.thread.start()

    def _listen(self, kwargs: dict[str, str]) -> None:
        deadline = time.monotonic() + 30.0  # the hub starts after the credentials are told
        while not self.stop.is_set() and time.monotonic() < deadline:
            try:
                bus = can.Bus(interface="zenoh", channel="vehicle", **kwargs)
            except (can.CanError, ConnectionError, OSError):
                time.sleep(0.1)
                continue
            with bus:
                while not self.stop.is_set():
                    frame = bus.recv(timeout=0.1)
                    if frame is not None:
                        self.frames.append(frame)
            return


@pytest.mark.hil
def test_a_tool_given_to_a_run_hears_its_vehicle_can(tmp_path: Path) -> None:
    tool = Tool()
    scenario = load_scenario("single-red")
    result = run_scenario(
        scenario,
        warner=scenario.warner,
        driver=None,
        mode="lockstep",
        seed=None,
        out_dir=tmp_path / "run",
        unaided=False,
        can_tools=("logger",),
        on_can_tools=tool.attach,
    )
    tool.stop.set()
    assert tool.thread is not None
    tool.thread.join(5.0)
    assert result.ok, result.error
    assert tool.frames, "the tool heard no CAN frame of the run"
    assert {frame.channel for frame in tool.frames} == {"vehicle"}
