"""The rig's own faults: warner-stall, warner-restart and cpu-load act on the warner's
process in their window and only there (on a recording stand-in of the run's processes, and
in one short realtime run judged from its recording and metrics.json); lockstep refuses them."""

from __future__ import annotations

import json
import signal
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest
from mcap.reader import make_reader
from support.lockstep_runs import run_ok, warm_run_fn
from support.recordings import decoded_recording

from hil.faults import ALL_KINDS
from hil.faults.rig import RigFault
from hil.run.fault_control import FaultsNotInLockstep, build_rig_faults
from hil.run.rig import RigError, run_scenario
from hil.scenarios import load_scenario
from rlrws.messages.faults import FaultError, FaultSpec

TIMES = [round(0.1 * k, 1) for k in range(61)]


class Control:
    """A run's processes as the faults see them: what was done to the warner, and when."""

    def __init__(self) -> None:
        self.now_s = 0.0
        self.calls: list[tuple[float, str]] = []

    def signal_warner(self, signum: int) -> None:
        self.calls.append((self.now_s, signal.Signals(signum).name))

    def kill_warner(self) -> None:
        self.calls.append((self.now_s, "kill"))

    def start_warner(self) -> None:
        self.calls.append((self.now_s, "start"))

    def load_warner_cpu(self, processes: int) -> Callable[[], float]:
        self.calls.append((self.now_s, f"load x{processes}"))

        def stop() -> float:
            self.calls.append((self.now_s, "unload"))
            return 1.5

        return stop


def drive(kind: str, end_at_s: float = 6.0, **spec: Any) -> tuple[RigFault, Control]:
    fault = ALL_KINDS.build(FaultSpec(kind=kind, **spec))
    control = Control()
    for t in TIMES:
        if t > end_at_s:
            break
        control.now_s = t
        fault.at(t, control)
    fault.end(end_at_s, control)
    return fault, control


def test_a_stall_stops_the_warner_for_its_window_only() -> None:
    fault, control = drive("warner-stall", start_s=2.0, duration_s=1.5)
    assert control.calls == [(2.0, "SIGSTOP"), (3.5, "SIGCONT")]
    report = fault.report([1.0, 2.0 - 1e-3, 3.6, 4.6])
    assert report["blind_s"] == pytest.approx(3.6 - 1.999) and report["resumed_at_s"] == 3.5


def test_a_stall_to_the_end_of_the_run_is_continued_when_it_ends() -> None:
    _, control = drive("warner-stall", start_s=2.0, end_at_s=4.0)
    assert control.calls == [(2.0, "SIGSTOP"), (4.0, "SIGCONT")]


def test_a_restart_kills_at_the_start_and_starts_again_at_the_end() -> None:
    fault, control = drive("warner-restart", start_s=2.0, duration_s=0.5)
    assert control.calls == [(2.0, "kill"), (2.5, "start")]
    report = fault.report([0.0, 1.0, 2.0, 5.0])
    assert (report["last_warning_before_s"], report["first_warning_after_s"]) == (1.0, 2.0)
    with pytest.raises(FaultError, match="needs duration_s"):
        ALL_KINDS.build(FaultSpec(kind="warner-restart", start_s=2.0))


def test_cpu_load_runs_for_its_window_only() -> None:
    fault, control = drive("cpu-load", start_s=1.0, duration_s=2.0, params={"processes": 2})
    assert control.calls == [(1.0, "load x2"), (3.0, "unload")]
    assert fault.report([])["load_cpu_s"] == 1.5
    _, control = drive("cpu-load", start_s=5.0, end_at_s=5.5)
    assert control.calls == [(5.0, "load x1"), (5.5, "unload")]


def test_lockstep_refuses_restart_and_load_naming_the_kind_and_holds_a_stall() -> None:
    spec = FaultSpec(kind="warner-restart", start_s=1.0, duration_s=1.0)
    with pytest.raises(FaultsNotInLockstep, match="'warner-restart' acts on the warner's process"):
        build_rig_faults([spec], "lockstep")
    assert len(build_rig_faults([spec], "realtime")) == 1
    (stall,) = build_rig_faults([FaultSpec(kind="warner-stall", start_s=3.0)], "lockstep")
    assert stall.lockstep_hold(10.0) == (3.0, 10.0)  # until the end: until the run's end


STALL, RESTART, LOAD = (4.5, 6.5), (8.5, 9.0), (15.5, 17.5)


def _scenario(*faults: dict[str, Any], duration_s: float) -> Any:
    sc = load_scenario("single-red")
    data = {**sc.model_dump(), "duration_s": duration_s}
    data["faults"] = list(faults)
    return type(sc).model_validate(data)


@pytest.mark.hil
def test_a_lockstep_stall_holds_the_warners_clock_for_its_window(tmp_path: Path) -> None:
    """Granted up to 6.5 s, the warner's clock then jumps to 9.5 s: no warning is made in
    between, the three that fell due come as one at 9.5 s, with the fixes that arrived
    meanwhile handled then (old on arrival: refused); the same scenario gives the same run."""
    sc = _scenario({"kind": "warner-stall", "start_s": 6.5, "duration_s": 3.0}, duration_s=16.0)
    runs = []
    for name in ("a", "b"):
        run_ok(sc, tmp_path / name, warner="rlrws")
        runs.append(tmp_path / name)
    with decoded_recording(runs[0]).open("rb") as stream:
        made = [
            json.loads(m.data)["message"]
            for _s, _c, m in make_reader(stream).iter_messages(
                topics=["/rlrws-warner/warner/warning"]
            )
        ]
    times = [w["t_s"] for w in made]
    assert times == [float(t) for t in range(7)] + [9.5] + [float(t) for t in range(10, 17)]
    assert "gnss clock offset" in made[7]["reason"]
    metrics = json.loads((runs[0] / "metrics.json").read_text())
    (stall,) = metrics["rig_faults"]
    assert (stall["held_from_s"], stall["held_until_s"], stall["blind_s"]) == (6.5, 9.5, 3.5)
    for name in ("metrics.json", "trajectory.csv"):
        assert (runs[0] / name).read_bytes() == (runs[1] / name).read_bytes(), name


def test_a_lockstep_run_with_a_rig_fault_is_refused_before_anything_starts(
    tmp_path: Path,
) -> None:
    sc = _scenario({"kind": "cpu-load", "start_s": 1.0}, duration_s=5.0)
    with pytest.raises(RigError, match="'cpu-load'.*realtime only"):
        run_scenario(sc, warner="rlrws", driver=None, mode="lockstep", seed=None, out_dir=tmp_path)
    assert not (tmp_path / "logs").exists()


@pytest.mark.hil
def test_stall_restart_and_load_in_one_realtime_run(tmp_path: Path) -> None:
    sc = _scenario(
        {"kind": "warner-stall", "start_s": STALL[0], "duration_s": STALL[1] - STALL[0]},
        {"kind": "warner-restart", "start_s": RESTART[0], "duration_s": RESTART[1] - RESTART[0]},
        {"kind": "cpu-load", "start_s": LOAD[0], "duration_s": LOAD[1] - LOAD[0]},
        duration_s=22.0,
    )
    res = warm_run_fn()(
        sc, warner="rlrws", driver=None, mode="realtime", seed=None, out_dir=tmp_path
    )
    assert res.ok, res.error
    with decoded_recording(tmp_path).open("rb") as stream:
        warnings = [
            json.loads(m.data)
            for _s, _c, m in make_reader(stream).iter_messages(
                topics=["/rlrws-warner/warner/warning"]
            )
        ]
    # in realtime a warning's deliver_at_s is when it was sent (its created_s, its t_s: when it
    # was due; a stalled warner's are late)
    sent = [(w["deliver_at_s"], w["seq"]) for w in warnings]
    # stalled: nothing sent in the window, warnings before it and once it goes on
    assert not [t for t, _ in sent if STALL[0] + 0.1 < t < STALL[1]]
    assert [t for t, _ in sent if STALL[0] - 1.0 <= t <= STALL[0] + 0.1]
    assert [t for t, _ in sent if STALL[1] <= t <= STALL[1] + 1.0]
    # restarted: the old process's last warning before the kill, a new one counting from 0
    # after the start, nothing from either between
    assert not [t for t, _ in sent if RESTART[0] + 0.1 < t < RESTART[1]]
    (restart_at,) = [i for i in range(1, len(sent)) if sent[i][1] < sent[i - 1][1]]
    assert sent[restart_at][1] == 0 and sent[restart_at][0] >= RESTART[1]
    metrics = json.loads((tmp_path / "metrics.json").read_text())
    reports = {r["kind"]: r for r in metrics["rig_faults"]}
    restart = reports["warner-restart"]
    assert restart["killed_at_s"] >= RESTART[0] and restart["started_at_s"] >= RESTART[1]
    assert restart["first_warning_after_s"] == pytest.approx(sent[restart_at][0], abs=0.2)
    assert restart["blind_s"] > RESTART[1] - RESTART[0]
    assert reports["warner-stall"]["blind_s"] > STALL[1] - STALL[0]
    load = reports["cpu-load"]
    assert LOAD[0] <= load["load_started_at_s"] < load["load_stopped_at_s"] <= LOAD[1] + 0.2
    assert load["load_cpu_s"] > 0.0  # the load ran (how much it got depends on the machine)
