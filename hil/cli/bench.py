"""`rlrws-hil bench`: the benchmarks of the warner, codec, bus and rig, or of a campaign."""

from __future__ import annotations

import argparse
import gc
import importlib
import math
import os
import platform
import time
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from rich.console import Console
from rich.table import Table

import hil.cli
from hil.cli.arguments import CliError, parse_out_file
from hil.judge.metrics import dumps_json
from hil.suite.matrix import RunFn
from hil.suite.progress import StepProgress, step_progress

if TYPE_CHECKING:
    from hil.cli.arguments import Subcommands

BENCH_SCHEMA = "rlrws-hil/bench/1"

BENCHES: tuple[tuple[str, str, str], ...] = (
    ("core", "rlrws.bench", "run_core_bench"),
    ("j2735", "rlrws.j2735.bench", "run_j2735_bench"),
    ("bus", "rlrws.bus.bench", "run_bus_bench"),
    ("rig", "hil.run.bench", "run_rig_bench"),
    ("campaign", "hil.campaign.bench", "run_campaign_bench"),
)
"""(name, module, function): each function takes no argument and returns a dict of numbers.
The rig's gives `lockstep_realtime_factor`, `realtime_pacing_error_ms_p99` and the warning's
age at the driver in realtime (`realtime_warning_age_ms_p99`, `realtime_late_warnings`); the
campaign's a campaign's runs per hour, its speed-up on cold runs and the CPU of a warm run."""
CAMPAIGN_BENCH = (BENCHES[-1],)
"""`bench --campaign`: the campaign section alone."""
PAPER_FAULTS_BENCH = ("paper_faults", "hil.campaign.paper_faults_bench", "run_paper_faults_bench")
"""`bench --paper-faults`: the built-in paper-faults campaign timed (opt-in: the longest job)."""


REFERENCE_LOOPS = 200_000
"""The size of the reference work (`reference_cpu_ms`): about 20-60 ms of CPU here."""


def reference_cpu_ms(repeats: int = 5) -> float:
    """CPU milliseconds of a fixed piece of interpreter work (dict updates and float
    arithmetic, like most of a run's Python), best of `repeats`: how fast this machine's
    cores run right now. A shared VM's cores drift by more than 2x between hours while its
    load average stays low, so a figure is comparable to another only beside this one."""
    best = math.inf
    for _ in range(repeats):
        start = time.process_time()
        table: dict[int, float] = {}
        for i in range(REFERENCE_LOOPS):
            table[i & 1023] = table.get(i & 1023, 0.0) + i * 0.5
        best = min(best, time.process_time() - start)
    return round(best * 1e3, 2)


def add_parser(sub: Subcommands) -> None:
    bench = sub.add_parser(
        "bench", help="benchmarks of the warner, codec, bus and rig", description=hil.cli.__doc__
    )
    bench.add_argument("--json", type=parse_out_file, help="write the results here")
    bench.add_argument(
        "--campaign",
        action="store_true",
        help="only the campaign bench: runs per hour on two workers, speed-up on cold runs, "
        "CPU seconds of a warm run",
    )
    bench.add_argument(
        "--paper-faults",
        action="store_true",
        help="also time the built-in paper-faults campaign on two workers (the longest job)",
    )
    bench.set_defaults(handler=handle)


def _import_bench(module: str, function: str) -> Callable[[], Mapping[str, Any]] | str:
    """The bench function, or why it is not there (module or function not written yet)."""
    try:
        mod = importlib.import_module(module)
    except ModuleNotFoundError as exc:
        if exc.name is not None and (module == exc.name or module.startswith(exc.name + ".")):
            return f"{module} does not exist"
        raise
    fn = getattr(mod, function, None)
    return fn if callable(fn) else f"{module}.{function} does not exist"


def run_benches(
    benches: Sequence[tuple[str, str, str]] | None = None,
    progress: StepProgress | None = None,
) -> dict[str, dict[str, Any]]:
    """Run every available bench (default BENCHES); each is `ok` with results, `skipped` or
    `error` with why, and carries the machine's load average and `reference_cpu_ms` before
    and after it and its wall time: every figure here moves with what else the cores are
    doing and how fast they run. `progress` is told before each bench and at the end."""
    out: dict[str, dict[str, Any]] = {}
    selected = BENCHES if benches is None else benches
    for done, (name, module, function) in enumerate(selected):
        if progress is not None:
            progress(done, len(selected), name)
        # Each bench starts from a collected heap: the objects the ones before it leave (the
        # core bench's CasADi and NumPy objects) would make the cyclic GC's full collections
        # during the rig's 70 s run cost it 0.5 s of its 4 s.
        gc.collect()
        gc.freeze()
        load_before, reference_before = os.getloadavg()[0], reference_cpu_ms()
        started = time.monotonic()
        out[name] = _run_one(module, function)
        wall_s = time.monotonic() - started
        out[name]["load_avg_1m"] = {"before": load_before, "after": os.getloadavg()[0]}
        out[name]["reference_cpu_ms"] = {"before": reference_before, "after": reference_cpu_ms()}
        out[name]["wall_s"] = wall_s
    if progress is not None:
        progress(len(selected), len(selected), "")
    return out


def _run_one(module: str, function: str) -> dict[str, Any]:
    try:
        fn = _import_bench(module, function)
        if isinstance(fn, str):
            return {"status": "skipped", "reason": fn}
        return {"status": "ok", "results": dict(fn())}
    except Exception as exc:  # noqa: BLE001 - one broken bench must not hide the others
        return {"status": "error", "reason": f"{type(exc).__name__}: {exc}"}


def _flatten(prefix: str, value: Any) -> list[tuple[str, str]]:
    if isinstance(value, Mapping):
        return [row for k, v in sorted(value.items()) for row in _flatten(f"{prefix}.{k}", v)]
    if isinstance(value, float):
        return [(prefix, f"{value:.4g}" if math.isfinite(value) else str(value))]
    return [(prefix, str(value))]


CPUINFO = Path("/proc/cpuinfo")


def cpu_model(cpuinfo: Path = CPUINFO) -> str:
    """The processor's model name (Linux's `/proc/cpuinfo`), else the platform's word for
    it, else "unknown". The same code's run costs 2x more on one kind of shared VM than on
    another at the same `reference_cpu_ms`: two benches compare only on the same kind."""
    try:
        for line in cpuinfo.read_text(encoding="utf-8", errors="replace").splitlines():
            name, sep, value = line.partition(":")
            if sep and name.strip() == "model name" and value.strip():
                return value.strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def _machine() -> dict[str, Any]:
    """What the figures were measured on: the processor, the CPUs this process may use, the
    load and the cores' speed (`reference_cpu_ms`) as the file is written."""
    return {
        "cpu_model": cpu_model(),
        "cpus": len(os.sched_getaffinity(0)),
        "load_avg_1m_5m_15m": list(os.getloadavg()),
        "reference_cpu_ms": reference_cpu_ms(),
    }


def handle(args: argparse.Namespace, _run_fn: RunFn | None, console: Console) -> int:
    selected = CAMPAIGN_BENCH if args.campaign else BENCHES
    if args.paper_faults:
        selected = (*selected, PAPER_FAULTS_BENCH)
    with step_progress(console, "benches") as progress:
        benches = run_benches(selected, progress)
    table = Table(title="benchmarks", caption=f"{cpu_model()}, {len(os.sched_getaffinity(0))} CPUs")
    table.add_column("measure")
    table.add_column("value", justify="right")
    for name, bench in benches.items():
        if bench["status"] == "ok":
            for key, value in _flatten(name, bench["results"]):
                table.add_row(key, value)
            load, ref = bench["load_avg_1m"], bench["reference_cpu_ms"]
            table.add_row(
                f"{name} (wall s; load before, after; reference ms before, after)",
                f"{bench['wall_s']:.1f}; {load['before']:.1f}, {load['after']:.1f}; "
                f"{ref['before']:.0f}, {ref['after']:.0f}",
                style="dim",
            )
        else:
            style = "red" if bench["status"] == "error" else "dim"
            table.add_row(name, f"{bench['status']}: {bench['reason']}", style=style)
    console.print(table)
    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        try:
            text = dumps_json({"schema": BENCH_SCHEMA, "machine": _machine(), "benches": benches})
        except ValueError as exc:
            raise CliError(f"benchmark results cannot be written as JSON: {exc}", 1) from None
        args.json.write_text(text, encoding="utf-8")
        console.print(f"written {args.json}")
    return 1 if any(b["status"] == "error" for b in benches.values()) else 0
