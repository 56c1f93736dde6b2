"""A warm single-red run's CPU, every process's own: what a campaign pays per point.

A campaign's throughput is bounded by the CPU a run costs (two cores: runs per hour at most
7,200 over CPU seconds a run), so the bench counts it rather than wall time, which follows
the machine's load. Each run is what a campaign worker does for a point
(`hil.campaign.runner.run_point`): a fresh fork of a warm fork server
(`hil.campaign.forkserver`) that forks a zygote (`hil.run.zygote`) and runs
`hil.run.rig.run_scenario` with the run's processes started from it, no recorder and no
figure. Each process's CPU (user + system) is what `wait4` says when the rig reaps it
(`ForkedProcess.cpu_s`); the rig's is its own `getrusage` (SUMO runs inside it), and `zygote`
is the rest of what the run's fork reaped (the zygote and the intermediates it forks).

The same run cut to 15 s of simulated time separates the start-up from the steady cost:
`steady_cpu_ms_per_sim_s` = (CPU of the 70 s run - CPU of the 15 s run) / 55 s, from the
medians, in all and per process. One run of each length goes first and is not counted (it
fills the unaided run's cache and the OS's file caches, as the first point of a campaign
does).

Beside them, the floor a run's plumbing stands on: the same scenario in the loop with the
warner's core called in-process (`hil.run.mil`: SUMO, the driver, the oracle, the core at the
process's rates; no J2735, no bus, no processes, no shell), each in a fresh fork of the same
server, its CPU its own `getrusage`: `mil_cpu_s_p50`, `mil_cpu_s_15s_p50`,
`mil_steady_cpu_ms_per_sim_s`, and `run_over_mil`, the run's CPU over the floor's.

`python -m hil.campaign.run_cpu [--runs N] [--json FILE]` runs it alone (about 11 s of CPU a
pair of runs and their floors); `rlrws-hil bench --campaign` includes it.
"""

from __future__ import annotations

import json
import resource
import statistics
import tempfile
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from hil.campaign.forkserver import ForkServer
from hil.run.zygote import ForkedProcess, Zygote
from rlrws.common.input_errors import OneLineParser

if TYPE_CHECKING:
    from hil.scenarios.model import Scenario

SCENARIO = "single-red"
CUT_S = 15.0
"""The simulated time of the short run: past the warner's start-up and the first warnings
that need its core (t = 14 s), so what the long run adds is the steady cost."""
RUNS = 3
RIG = "rig"
ZYGOTE = "zygote"
MEASURE_FN = "hil.campaign.run_cpu:measure_run"
MEASURE_MIL_FN = "hil.campaign.run_cpu:measure_mil"


class CountingLauncher:
    """A zygote that keeps each process it starts under the process's name (its log file's
    stem, `logs/<name>.log`), for their CPU once reaped."""

    def __init__(self, zygote: Zygote) -> None:
        self._zygote = zygote
        self.started: dict[str, ForkedProcess] = {}

    def spawn(
        self, module: str, argv: Sequence[str], env: dict[str, str], log_path: Path
    ) -> ForkedProcess:
        proc = self._zygote.spawn(module, argv, env, log_path)
        self.started[log_path.stem] = proc
        return proc


def _scenario(duration_s: float | None) -> Scenario:
    """The measured scenario, cut to `duration_s` simulated seconds (None: whole)."""
    from hil.scenarios.loader import load_scenario

    scenario = load_scenario(SCENARIO)
    if duration_s is None:
        return scenario
    return scenario.model_copy(update={"duration_s": duration_s})


def _cpu_s(who: int) -> float:
    usage = resource.getrusage(who)
    return usage.ru_utime + usage.ru_stime


def measure_run(duration_s: float | None, out_dir: Path) -> dict[str, float]:
    """In a fresh fork of a warm fork server: run single-red (cut to `duration_s` simulated
    seconds; None: whole) as a campaign point does, and return each process's CPU seconds."""
    from hil.run.rig import run_scenario

    scenario = _scenario(duration_s)
    children_before_s = _cpu_s(resource.RUSAGE_CHILDREN)
    with Zygote.start() as zygote:
        launcher = CountingLauncher(zygote)
        result = run_scenario(
            scenario,
            warner=scenario.warner,
            driver=None,
            mode="lockstep",
            seed=None,
            out_dir=out_dir,
            record=False,
            figure=False,
            launcher=launcher,
        )
    if not result.ok:
        raise RuntimeError(f"the measured run failed: {result.error}")
    cpu = {name: proc.cpu_s for name, proc in launcher.started.items()}
    if any(value is None for value in cpu.values()):
        raise RuntimeError(f"a process of the run was not reaped: {cpu}")
    by_process = {name: float(value) for name, value in cpu.items() if value is not None}
    reaped_s = _cpu_s(resource.RUSAGE_CHILDREN) - children_before_s
    by_process[ZYGOTE] = max(0.0, reaped_s - sum(by_process.values()))
    by_process[RIG] = _cpu_s(resource.RUSAGE_SELF)
    return by_process


def measure_mil(duration_s: float | None) -> float:
    """In a fresh fork of a warm fork server: single-red (cut to `duration_s`; None: whole)
    in the loop with the core in-process (`hil.run.mil`), and its CPU seconds."""
    from hil.run.mil import run_mil

    scenario = _scenario(duration_s)
    run_mil(scenario, scenario.warner)
    return _cpu_s(resource.RUSAGE_SELF)


def _medians(samples: list[dict[str, float]]) -> dict[str, float]:
    names = sorted({name for sample in samples for name in sample})
    return {n: statistics.median(s.get(n, 0.0) for s in samples) for n in names}


def run_cpu_bench(out_root: Path | None = None, runs: int = RUNS) -> dict[str, Any]:
    """`run_cpu_s_p50`, `steady_cpu_ms_per_sim_s`, their split by process and the in-process
    floor beside them (the module)."""
    from hil.scenarios.loader import load_scenario

    full_s = load_scenario(SCENARIO).duration_s
    out_root = Path(out_root or tempfile.mkdtemp(prefix="bench-run-cpu-"))
    server = ForkServer(out_root / "forkserver.log", out_root / "tmp")
    samples: dict[float, list[dict[str, float]]] = {full_s: [], CUT_S: []}
    mil: dict[float, list[float]] = {full_s: [], CUT_S: []}
    try:
        for i in range(runs + 1):
            for duration_s in (full_s, CUT_S):
                run_dir = out_root / f"{SCENARIO}-{duration_s:g}s-{i}"
                cpu = _call(server, MEASURE_FN, duration_s, run_dir)
                mil_cpu = _call(server, MEASURE_MIL_FN, duration_s)
                if i:  # the first pair warms the caches
                    samples[duration_s].append(cpu)
                    mil[duration_s].append(mil_cpu)
    finally:
        server.close()
    full, cut = _medians(samples[full_s]), _medians(samples[CUT_S])
    totals = {d: statistics.median(sum(s.values()) for s in samples[d]) for d in samples}
    mil_p50 = {d: statistics.median(values) for d, values in mil.items()}
    steady_s = full_s - CUT_S
    return {
        "mil_cpu_s_p50": round(mil_p50[full_s], 3),
        "mil_cpu_s_15s_p50": round(mil_p50[CUT_S], 3),
        "mil_steady_cpu_ms_per_sim_s": round(
            (mil_p50[full_s] - mil_p50[CUT_S]) / steady_s * 1e3, 1
        ),
        "run_over_mil": round(totals[full_s] / mil_p50[full_s], 2),
        "run_cpu_runs": runs,
        "run_cpu_s_p50": round(totals[full_s], 3),
        "run_cpu_s_15s_p50": round(totals[CUT_S], 3),
        "steady_cpu_ms_per_sim_s": round((totals[full_s] - totals[CUT_S]) / steady_s * 1e3, 1),
        "run_cpu_s_by_process": {n: round(v, 3) for n, v in full.items()},
        "run_cpu_s_15s_by_process": {n: round(v, 3) for n, v in cut.items()},
        "steady_cpu_ms_per_sim_s_by_process": {
            n: round((full[n] - cut.get(n, 0.0)) / steady_s * 1e3, 1) for n in full
        },
    }


def _call(server: ForkServer, fn: str, *args: Any) -> Any:
    code, result = server.call(fn, *args)
    if result is None:
        raise RuntimeError(f"the measured run's process failed (exit code {code})")
    return result


def main(argv: Sequence[str] | None = None) -> int:
    parser = OneLineParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=RUNS, help="measured runs of each length")
    parser.add_argument("--json", type=Path, help="write the results here")
    parser.add_argument("--out", type=Path, help="the runs' folders (default: a temporary one)")
    args = parser.parse_args(argv)
    if args.runs < 1:
        parser.error("--runs must be at least 1")
    text = json.dumps(run_cpu_bench(args.out, args.runs), indent=1, sort_keys=True)
    print(text)
    if args.json is not None:
        args.json.write_text(text + "\n", encoding="utf-8")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
