"""rlrws-hil command line: arguments, exit codes and messages, with a fake rig run_fn."""

from __future__ import annotations

import io
import json
import platform
import socket
import subprocess
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pytest
from rich.console import Console

from hil.cli import bench
from hil.cli import main as cli
from hil.scenarios.loader import BUILTIN_SCENARIOS
from hil.suite.matrix import PAPER_FORMULATION
from hil.writeup.run_folder import claim_run_folder, write_run_json


@dataclass
class Result:
    ok: bool
    error: str | None
    metrics: dict[str, Any]
    out_dir: Path


@dataclass
class FakeRun:
    """Records the call; returns a fixed outcome (the rig is tested with the rig)."""

    ok: bool = True
    error: str | None = None
    accepted: bool = True
    calls: list[dict[str, Any]] = field(default_factory=list)

    def __call__(self, scenario: Any, **kwargs: Any) -> Result:
        self.calls.append({"scenario": scenario.name, **kwargs})
        check = {"name": "no violation", "value": False, "limit": False, "passed": self.accepted}
        metrics = {
            "driver": kwargs["driver"] or "compliant",
            "peak_decel_mps2": 1.1,
            "acceptance": {"passed": self.accepted, "checks": [check]},
        }
        return Result(self.ok, self.error, metrics, kwargs["out_dir"])


def _console() -> tuple[Console, io.StringIO]:
    buf = io.StringIO()
    return Console(file=buf, width=160), buf


def test_run_passes_options_to_the_rig(tmp_path: Path) -> None:
    fake, (console, buf) = FakeRun(), _console()
    argv = ["run", "single-red", "--warner", "baseline", "--driver", "partial",
            "--mode", "realtime", "--seed", "4", "--out", str(tmp_path),
            "--shared-cpus", "--shadow", "rlrws", "--shadow", "baseline"]  # fmt: skip
    assert cli.main(argv, run_fn=fake, console=console) == 0
    progress = fake.calls[0].pop("progress")  # the run's progress bar (hil.suite.progress)
    assert fake.calls == [
        {"scenario": "single-red", "warner": "baseline", "driver": "partial",
         "mode": "realtime", "seed": 4, "out_dir": tmp_path, "dut_core": False,
         "shadows": ("rlrws", "baseline")}
    ]  # fmt: skip
    assert callable(progress)
    text = buf.getvalue()
    assert "peak_decel_mps2" in text and "1.1" in text and "accepted" in text


def test_run_names_each_shadow_with_its_first_warning(tmp_path: Path) -> None:
    quality = {"flip_flops": 0, "nuisance_s": 5.0, "green_at_red_s": 0.0, "missed": False}
    shadow = {"first_warning_t_s": 14.0, "warning_quality": quality}

    @dataclass
    class ShadowRun(FakeRun):
        def __call__(self, scenario: Any, **kwargs: Any) -> Result:
            result = super().__call__(scenario, **kwargs)
            result.metrics["shadows"] = {"baseline": shadow}
            return result

    console, buf = _console()
    argv = ["run", "single-red", "--shadow", "baseline", "--out", str(tmp_path)]
    assert cli.main(argv, run_fn=ShadowRun(), console=console) == 0
    assert (
        "shadow baseline: first warning 14.0 s, flip-flops 0, nuisance 5.0 s, green at red 0.0 s"
        in buf.getvalue()
    )
    with pytest.raises(SystemExit):  # argparse: a registered warner only
        cli.main([*argv[:2], "--shadow", "nobody"], run_fn=FakeRun(), console=console)


def test_run_shows_the_surrogate_safety_measures(tmp_path: Path) -> None:
    surrogate = {"ttc_min_s": 2.5, "drac_max_mps2": 1.75, "ttc_exposure_s": 0.0}

    @dataclass
    class SafetyRun(FakeRun):
        def __call__(self, scenario: Any, **kwargs: Any) -> Result:
            result = super().__call__(scenario, **kwargs)
            result.metrics["surrogate_safety"] = {**surrogate, "dilemma_at_yellow": None}
            return result

    console, buf = _console()
    argv = ["run", "single-red", "--out", str(tmp_path)]
    assert cli.main(argv, run_fn=SafetyRun(), console=console) == 0
    lines = buf.getvalue().splitlines()
    for key, value in (*surrogate.items(), ("dilemma_at_yellow", "–")):
        (line,) = [x for x in lines if f"surrogate_safety.{key} " in x]
        assert line.rstrip(" │").endswith(str(value)), line


def test_run_pairs_by_default_shows_the_verdict_and_no_unaided_turns_it_off(
    tmp_path: Path,
) -> None:
    vs = {
        "verdict": "worse",
        "reason": "adds a red-light violation",
        "unaided": {"driver": "human"},
    }

    @dataclass
    class PairedRun(FakeRun):
        def __call__(self, scenario: Any, **kwargs: Any) -> Result:
            result = super().__call__(scenario, **kwargs)
            result.metrics["vs_unaided"] = vs
            return result

    fake, (console, buf) = PairedRun(), _console()
    argv = ["run", "single-red", "--out", str(tmp_path)]
    assert cli.main(argv, run_fn=fake, console=console) == 0
    assert "unaided" not in fake.calls[0]  # the rig's default: paired
    assert "vs unaided (human): worse, adds a red-light violation" in buf.getvalue()
    assert cli.main([*argv, "--no-unaided"], run_fn=fake, console=console) == 0
    assert fake.calls[1]["unaided"] is False


def test_run_decodes_the_recording_only_when_asked(tmp_path: Path) -> None:
    fake, (console, _buf) = FakeRun(), _console()
    argv = ["run", "single-red", "--out", str(tmp_path)]
    assert cli.main(argv, run_fn=fake, console=console) == 0
    assert "decode" not in fake.calls[0]  # the rig's default: raw frames, decoded on first use
    assert cli.main([*argv, "--decode"], run_fn=fake, console=console) == 0
    assert fake.calls[1]["decode"] is True


def test_run_serves_foxglove_only_when_asked_and_prints_the_url(tmp_path: Path) -> None:
    fake, (console, buf) = FakeRun(), _console()
    argv = ["run", "single-red", "--out", str(tmp_path)]
    assert cli.main(argv, run_fn=fake, console=console) == 0
    assert "foxglove_port" not in fake.calls[0] and "ws://" not in buf.getvalue()
    with socket.socket() as probe:  # a port free a moment ago
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    assert cli.main([*argv, "--foxglove", str(port)], run_fn=fake, console=console) == 0
    assert fake.calls[1]["foxglove_port"] == port
    assert f"live in Foxglove: ws://127.0.0.1:{port}" in buf.getvalue()


def test_run_foxglove_defaults_to_the_apps_port(tmp_path: Path) -> None:
    fake, (console, _buf) = FakeRun(), _console()
    with socket.socket() as probe:
        probe.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            probe.bind(("127.0.0.1", 8765))
        except OSError:
            pytest.skip("port 8765 is taken on this machine")
    argv = ["run", "single-red", "--out", str(tmp_path), "--foxglove"]
    assert cli.main(argv, run_fn=fake, console=console) == 0
    assert fake.calls[0]["foxglove_port"] == 8765


def test_run_foxglove_on_a_port_in_use_exits_2_in_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    fake, (console, _buf) = FakeRun(), _console()
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        argv = ["run", "single-red", "--out", str(tmp_path), "--foxglove", str(port)]
        assert cli.main(argv, run_fn=fake, console=console) == 2
    err = capsys.readouterr().err
    assert f"cannot serve Foxglove on 127.0.0.1:{port}: Address already in use" in err
    assert len(err.strip().splitlines()) == 1 and not fake.calls


@pytest.mark.parametrize("port", ["0", "65536", "http"])
def test_run_foxglove_on_no_port_exits_2(port: str, capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        cli.main(["run", "single-red", "--foxglove", port], run_fn=FakeRun())
    assert exc.value.code == 2
    assert f"{port!r} is not a TCP port (1-65535)" in capsys.readouterr().err


def test_run_defaults_come_from_the_scenario(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(tmp_path)
    fake, (console, _) = FakeRun(), _console()
    assert cli.main(["run", "single-red"], run_fn=fake, console=console) == 0
    call = fake.calls[0]
    assert call["warner"] == "rlrws" and call["driver"] is None and call["seed"] is None
    assert call["mode"] == "lockstep" and call["out_dir"] == Path("out") / "single-red"
    assert call["dut_core"] is True


def test_unknown_scenario_exits_2_with_the_names(capsys: pytest.CaptureFixture[str]) -> None:
    fake, (console, _) = FakeRun(), _console()
    assert cli.main(["run", "no-such-scenario"], run_fn=fake, console=console) == 2
    err = capsys.readouterr().err
    assert "unknown scenario 'no-such-scenario'" in err
    assert all(name in err for name in BUILTIN_SCENARIOS)
    assert not fake.calls


def test_bad_scenario_file_exits_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bad = tmp_path / "bad.toml"
    bad.write_text("name = \n")
    fake, (console, _) = FakeRun(), _console()
    assert cli.main(["run", str(bad)], run_fn=fake, console=console) == 2
    assert "bad.toml" in capsys.readouterr().err
    assert cli.main(["run", str(tmp_path / "missing.toml")], run_fn=fake, console=console) == 2
    assert "not found" in capsys.readouterr().err


def test_a_dead_warner_fails_the_run_with_its_reason(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    fake = FakeRun(ok=False, error="rlrws-warner exited with code -9 at t=3.2 s")
    console, _ = _console()
    assert (
        cli.main(["run", "single-red", "--out", str(tmp_path)], run_fn=fake, console=console) == 1
    )
    assert "rlrws-warner exited with code -9 at t=3.2 s" in capsys.readouterr().err

    def raising(*_a: Any, **_k: Any) -> Result:
        raise TimeoutError("no ack from rlrws-warner for T=1.0 within 5 s")

    assert (
        cli.main(["run", "single-red", "--out", str(tmp_path)], run_fn=raising, console=console)
        == 1
    )
    assert "TimeoutError: no ack from rlrws-warner" in capsys.readouterr().err


def test_rejected_run_exits_1(tmp_path: Path) -> None:
    console, buf = _console()
    fake = FakeRun(accepted=False)
    assert (
        cli.main(["run", "single-red", "--out", str(tmp_path)], run_fn=fake, console=console) == 1
    )
    assert "not accepted" in buf.getvalue()


def test_bad_arguments_exit_2(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        cli.main(["run", "single-red", "--warner", "magic"])
    assert exc.value.code == 2
    assert "invalid choice 'magic'" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("seed", "message"),
    [
        ("-5", "seed must be 0 <= seed < 2^31"),
        ("2147483648", "seed must be 0 <= seed < 2^31"),
        ("1.5", "not an integer: '1.5'"),
    ],
)
@pytest.mark.parametrize("command", ["run", "suite"])
def test_a_seed_sumo_or_numpy_would_refuse_exits_2(
    command: str, seed: str, message: str, capsys: pytest.CaptureFixture[str]
) -> None:
    fake = FakeRun()
    args = [command, "single-red"] if command == "run" else [command]
    with pytest.raises(SystemExit) as exc:
        cli.main([*args, "--seed", seed], run_fn=fake)
    assert exc.value.code == 2
    assert message in capsys.readouterr().err and not fake.calls


def test_suite_runs_the_selected_scenarios_and_writes_junit(tmp_path: Path) -> None:
    fake, (console, buf) = FakeRun(), _console()
    junit = tmp_path / "junit.xml"
    argv = [
        "suite",
        "--out",
        str(tmp_path / "s"),
        "--junit",
        str(junit),
        "--scenario",
        "single-red",
    ]
    code = cli.main(argv, run_fn=fake, console=console)
    # single-red: proposed (tuned, then the paper's formulation), baseline, sumo-default and
    # the red-runner run
    assert [(c["warner"], c["driver"]) for c in fake.calls] == [
        ("rlrws", None), ("rlrws", None), ("baseline", None), ("none", "sumo-default"),
        ("rlrws", "red-runner"),
    ]  # fmt: skip
    assert [c["warner_settings"] for c in fake.calls][:2] == [{}, PAPER_FORMULATION]
    assert code == 1  # the fake's metrics cannot meet the reproduction targets
    assert junit.is_file() and (tmp_path / "s" / "report.md").is_file()
    assert "reproduction targets" in buf.getvalue()


def _killed_run(folder: Path) -> Path:
    """A folder a run started in and never ended in (its rig was SIGKILLed): no run.json."""
    claim_run_folder(folder).release()
    return folder


def test_run_says_it_replaces_an_unfinished_run_in_its_folder(tmp_path: Path) -> None:
    fake, (console, buf) = FakeRun(), _console()
    out = _killed_run(tmp_path / "run")
    assert cli.main(["run", "single-red", "--out", str(out)], run_fn=fake, console=console) == 0
    assert f"unfinished run in {out} (no run.json): cleared, this run replaces it" in buf.getvalue()
    write_run_json(out, "passed", "ok")  # a finished run is no news
    fake, (console, buf) = FakeRun(), _console()
    assert cli.main(["run", "single-red", "--out", str(out)], run_fn=fake, console=console) == 0
    assert "unfinished run in" not in buf.getvalue()


def test_suite_says_which_unfinished_runs_it_runs_again(tmp_path: Path) -> None:
    fake, (console, buf) = FakeRun(), _console()
    again = _killed_run(tmp_path / "s" / "single-red" / "baseline")
    left = _killed_run(tmp_path / "s" / "flow-red" / "proposed")
    argv = ["suite", "--out", str(tmp_path / "s"), "--scenario", "single-red"]
    cli.main(argv, run_fn=fake, console=console)
    text = buf.getvalue()
    assert f"unfinished run in {again} (no run.json): run again" in text
    assert f"unfinished run in {left} (no run.json): not a run of this suite, left as it is" in text


def test_bench_merges_available_benches(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    module = tmp_path / "fake_bench_mod.py"
    module.write_text(
        "def good():\n    return {'p50_ms': 1.25, 'nested': {'n': 3}}\n"
        "def bad():\n    raise RuntimeError('bus did not start')\n"
    )
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.setattr(
        bench,
        "BENCHES",
        (
            ("good", "fake_bench_mod", "good"),
            ("bad", "fake_bench_mod", "bad"),
            ("absent", "no_such_bench_module", "run"),
            ("nofn", "fake_bench_mod", "missing"),
        ),
    )
    console, buf = _console()
    out = tmp_path / "bench.json"
    assert cli.main(["bench", "--json", str(out)], console=console) == 1  # one bench errored
    data = json.loads(out.read_text())
    benches = data["benches"]
    assert benches["good"]["status"] == "ok"
    assert benches["good"]["results"] == {"p50_ms": 1.25, "nested": {"n": 3}}
    assert benches["bad"]["status"] == "error" and "bus did not start" in benches["bad"]["reason"]
    assert benches["absent"]["status"] == "skipped"
    assert benches["absent"]["reason"] == "no_such_bench_module does not exist"
    assert benches["nofn"]["status"] == "skipped"
    assert "good.nested.n" in buf.getvalue()
    assert bench.cpu_model() in buf.getvalue()  # what the figures were measured on
    assert "4/4 benches" in buf.getvalue()  # the progress bar, drawn once at the end here
    # every section carries the load and the cores' speed it was measured under, and the
    # file the machine
    for section in benches.values():
        assert set(section["load_avg_1m"]) == {"before", "after"}
        assert set(section["reference_cpu_ms"]) == {"before", "after"}
        assert all(v > 0.0 for v in section["reference_cpu_ms"].values())
        assert section["wall_s"] >= 0.0
    assert data["machine"]["cpus"] >= 1
    assert data["machine"]["cpu_model"] == bench.cpu_model() != ""
    assert len(data["machine"]["load_avg_1m_5m_15m"]) == 3
    assert data["machine"]["reference_cpu_ms"] > 0.0


def test_the_cpu_model_is_cpuinfos_model_name_else_the_platforms(tmp_path: Path) -> None:
    info = tmp_path / "cpuinfo"
    info.write_text("processor\t: 0\nvendor_id\t: AuthenticAMD\nmodel name\t: AMD EPYC 7B13\n\n")
    assert bench.cpu_model(info) == "AMD EPYC 7B13"
    info.write_text("processor\t: 0\nmodel name\t:\n")  # an empty name says nothing
    assert bench.cpu_model(info) == (platform.processor() or "unknown")
    assert bench.cpu_model(tmp_path / "absent") == (platform.processor() or "unknown")


def test_the_reference_work_is_a_positive_cpu_time_that_grows_with_its_size(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """The machine's speed figure measures work, not a clock's tick: twice the loops, more
    CPU (best of several, so one preemption does not decide it)."""
    small = bench.reference_cpu_ms(repeats=3)
    monkeypatch.setattr(bench, "REFERENCE_LOOPS", bench.REFERENCE_LOOPS * 4)
    large = bench.reference_cpu_ms(repeats=3)
    assert 0.0 < small < large


def test_each_bench_starts_from_a_collected_heap(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Cyclic garbage one bench leaves is not the next one's to collect (it cost the rig 0.5 s)."""
    module = tmp_path / "gc_bench_mod.py"
    module.write_text(
        "import gc\n"
        "def litter():\n"
        "    for _ in range(5000):\n"
        "        a = []; a.append(a)\n"
        "    return {}\n"
        "def sweep():\n"
        "    return {'found': gc.collect()}\n"
    )
    monkeypatch.syspath_prepend(str(tmp_path))
    benches = bench.run_benches([("a", "gc_bench_mod", "litter"), ("b", "gc_bench_mod", "sweep")])
    assert benches["b"]["results"]["found"] < 100


def test_help_lists_the_commands(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        cli.main(["--help"])
    assert exc.value.code == 0
    out = capsys.readouterr().out
    assert all(cmd in out for cmd in ("run", "suite", "bench"))


@pytest.mark.processes
def test_the_console_script_exits_with_mains_code(tmp_path: Path) -> None:
    script = Path(sys.executable).with_name("rlrws-hil")
    argv = [str(script)] if script.exists() else [sys.executable, "-m", "hil.cli.main"]
    res = subprocess.run(
        [*argv, "run", "no-such-scenario", "--out", str(tmp_path)],
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert res.returncode == 2, res.stderr
    assert "no-such-scenario" in res.stderr
    res = subprocess.run(
        [*argv, "run", "single-red", "--seed", "-5", "--out", str(tmp_path)],
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert res.returncode == 2, res.stderr
    assert "argument --seed: seed must be 0 <= seed < 2^31" in res.stderr
    assert "Traceback" not in res.stderr and not any(tmp_path.iterdir())
