"""`rlrws-hil run`: one scenario, its metrics and acceptance checks on the terminal."""

from __future__ import annotations

import argparse
import contextlib
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from rich.console import Console
from rich.table import Table

from hil.cli.arguments import (
    MODES,
    CliError,
    add_dut_arguments,
    dut_kwargs,
    load,
    parse_out_dir,
    parse_seed,
    rig_run_fn,
)
from hil.judge.metrics import lookup_metric
from hil.run.participants import RECORDING_FILE
from hil.run.zygote import run_launcher
from hil.scenarios.driver_params import driver_names
from hil.scenarios.loader import BUILTIN_SCENARIOS
from hil.scenarios.warners import warner_choices
from hil.suite.matrix import RunFn
from hil.suite.progress import step_progress
from hil.writeup.run_folder import is_unfinished, say_unfinished
from rlrws.bus.config import free_port
from rlrws.bus.foxglove_settings import (
    DEFAULT_PORT,
    FoxgloveSettings,
    LiveViewError,
    check_free,
)
from rlrws.core.registry import warner_names

if TYPE_CHECKING:
    from hil.cli.arguments import Subcommands

RUN_SUMMARY_KEYS = (
    "red_light_violation",
    "collision",
    "stopped_before_bar",
    "stop_gap_m",
    "peak_decel_mps2",
    "peak_jerk_mps3",
    "min_time_headway_s",
    "min_ttc_s",
    "warning_max",
    "warning_color_changes",
    "first_warning_lead_s",
    "spat_age_ms_p50",
    "cycle_ms_p50",
    "cycle_ms_p99",
    "deadline_misses",
    "warning_age_ms_p99",
    "late_warnings",
    "surrogate_safety.ttc_min_s",
    "surrogate_safety.drac_max_mps2",
    "surrogate_safety.ttc_exposure_s",
    "surrogate_safety.dilemma_at_yellow",
)


def add_parser(sub: Subcommands) -> None:
    run = sub.add_parser("run", help="run one scenario", description="Run one scenario.")
    run.add_argument(
        "scenario",
        metavar="SCENARIO_OR_FILE",
        help=f"a built-in scenario ({', '.join(BUILTIN_SCENARIOS)}) or a scenario .toml file",
    )
    run.add_argument("--warner", choices=warner_choices(), help="default: the scenario's warner")
    add_dut_arguments(run)
    run.add_argument(
        "--shadow",
        action="append",
        choices=warner_names(),
        metavar="WARNER",
        help="also run this registered warner on the same inputs, recorded and scored but never "
        "shown to the driver (repeatable)",
    )
    run.add_argument("--driver", choices=driver_names(), help="default: the scenario's driver")
    run.add_argument("--mode", choices=MODES, default="lockstep")
    run.add_argument("--seed", type=parse_seed, help="default: the scenario's seed")
    run.add_argument("--out", type=parse_out_dir, help="output folder (default out/<scenario>)")
    run.add_argument(
        "--shared-cpus",
        action="store_true",
        help="do not give the warner a CPU of its own while it starts, nor (lockstep) keep "
        "the run on that CPU after (see hil.run.cpus)",
    )
    run.add_argument(
        "--cold-start",
        action="store_true",
        help="start each process of the run as an interpreter of its own (default: forks of a "
        "zygote that made their imports once, same results; hil.run.zygote)",
    )
    run.add_argument(
        "--no-unaided",
        action="store_true",
        help="no paired unaided run and no vs_unaided in metrics.json (hil.run.unaided)",
    )
    run.add_argument(
        "--decode",
        action="store_true",
        help="give recording.mcap its decoded channels and GNSS fixes before returning, so "
        "Foxglove opens it as it is (without: raw frames only; `rlrws-record --decode-from` "
        "adds them later)",
    )
    run.add_argument(
        "--foxglove",
        type=_port,
        nargs="?",
        const=DEFAULT_PORT,
        metavar="PORT",
        help="serve the run live to Foxglove on ws://127.0.0.1:PORT (default "
        f"{DEFAULT_PORT}), with the recording's channels (docs/foxglove.md)",
    )
    run.add_argument(
        "--display",
        nargs="?",
        const=0,
        type=_port,
        metavar="PORT",
        help="watch the run in a browser: rlrws-display on 127.0.0.1:PORT (default: a free "
        "port) with read-only rights on the run's bus; the URL is printed (docs/display.md)",
    )
    run.add_argument(
        "--can-tool",
        action="append",
        default=[],
        metavar="NAME",
        help="a python-can tool (can.logger, can.viewer) reads the run's vehicle CAN as user "
        "NAME: its credentials are made and the command lines to attach it printed "
        "(repeatable; a lockstep run does not wait for it: watch a --mode realtime run)",
    )
    run.set_defaults(handler=handle)


def _port(text: str) -> int:
    """A TCP port for `--foxglove` and `--display`: 1-65535 (the URL is printed before the run
    starts)."""
    try:
        port = int(text)
    except ValueError:
        port = 0
    if not 1 <= port <= 65535:
        raise argparse.ArgumentTypeError(f"{text!r} is not a TCP port (1-65535)")
    return port


def _live_view(port: int | None, console: Console) -> dict[str, int]:
    """The rig's keyword for `--foxglove`, its port checked free and its URL printed."""
    if port is None:
        return {}
    try:
        check_free(FoxgloveSettings(port=port))
    except LiveViewError as err:
        raise CliError(f"--foxglove: {err}", 2) from None
    console.print(f"live in Foxglove: ws://127.0.0.1:{port} (open connection, Foxglove WebSocket)")
    return {"foxglove_port": port}


def _display(port: int | None, console: Console) -> dict[str, int]:
    """The run's `display_port` keyword (none without `--display`), its URL printed."""
    if port is None:
        return {}
    port = port or free_port()
    console.print(f"display: driver view http://127.0.0.1:{port}/  rig view /rig", soft_wrap=True)
    return {"display_port": port}


def can_tool_commands(endpoint: str, run_id: str, credentials_file: Path) -> list[str]:
    """The command lines that attach python-can's logger and viewer to a run's vehicle CAN
    (the `zenoh` interface, `rlrws.bus.can_zenoh`) with a tool's credentials."""
    bus = (
        f"-i zenoh -c vehicle --bus-kwargs endpoint={endpoint} run_id={run_id} "
        f"credentials_file={credentials_file}"
    )
    return [f"python -m can.logger {bus} -f vehicle.blf", f"python -m can.viewer {bus}"]


def _can_tools(names: Sequence[str], console: Console) -> dict[str, Any]:
    """The run's `can_tools` keywords (none without `--can-tool`): each tool's commands are
    printed once its credentials are written."""
    if not names:
        return {}

    def say(endpoint: str, run_id: str, files: dict[str, Path]) -> None:
        for name, path in files.items():
            for command in can_tool_commands(endpoint, run_id, path):
                console.print(f"CAN tool {name}: {command}", soft_wrap=True, markup=False)

    return {"can_tools": tuple(names), "on_can_tools": say}


def handle(args: argparse.Namespace, run_fn: RunFn | None, console: Console) -> int:
    scenario = load(args.scenario)
    warm = run_fn is None and not args.cold_start  # the rig's processes: forks of a zygote
    run_fn = run_fn or rig_run_fn()
    out_dir = args.out or Path("out") / scenario.name
    warner = args.warner or scenario.warner
    dut = dut_kwargs(args)
    if dut:
        warner = "external"
    unpaired = {"unaided": False} if args.no_unaided else {}
    decoded = {"decode": True} if args.decode else {}
    displayed = _display(args.display, console)
    live = _live_view(args.foxglove, console)
    tools = _can_tools(args.can_tool, console)
    if is_unfinished(out_dir):
        say_unfinished(console, [out_dir], lambda _f: "cleared, this run replaces it")
    try:
        with (
            run_launcher() if warm else contextlib.nullcontext() as launcher,
            step_progress(console, "simulated s") as progress,
        ):
            result = run_fn(
                scenario,
                warner=warner,
                driver=args.driver,
                mode=args.mode,
                seed=args.seed,
                out_dir=out_dir,
                dut_core=not args.shared_cpus,
                shadows=tuple(args.shadow or ()),
                **dut,
                **unpaired,
                **decoded,
                **displayed,
                **live,
                **tools,
                **({} if launcher is None else {"launcher": launcher}),
                progress=progress,
            )
    except ValueError as exc:
        raise CliError(f"run {scenario.name}: {exc}", 2) from None
    except Exception as exc:  # noqa: BLE001 - the rig's failure is the run's failure
        raise CliError(f"run {scenario.name} failed: {type(exc).__name__}: {exc}", 1) from None
    if not result.ok:
        raise CliError(f"run {scenario.name} failed: {result.error or 'no reason given'}", 1)
    if displayed:
        replay = result.out_dir / RECORDING_FILE
        console.print(f"the display stopped with the run; again: rlrws-display --replay {replay}")
    return _print_run(console, scenario.name, warner, result.metrics, result.out_dir)


def _print_run(
    console: Console, name: str, warner: str, metrics: Mapping[str, Any], out_dir: Path
) -> int:
    """The run's metrics table, its acceptance checks and shadows; 0 if it was accepted."""
    table = Table(title=f"{name}: warner {warner}, driver {metrics.get('driver')}")
    table.add_column("metric")
    table.add_column("value", justify="right")
    for key in RUN_SUMMARY_KEYS:
        value = lookup_metric(metrics, key)[1]
        table.add_row(key, "–" if value is None else str(value))
    console.print(table)
    acceptance = metrics.get("acceptance", {"passed": False, "checks": []})
    for check in acceptance["checks"]:
        mark = "[green]PASS[/]" if check["passed"] else "[red]FAIL[/]"
        console.print(f"{mark} {check['name']}: {check['value']} (limit {check['limit']})")
    if "vs_unaided" in metrics:
        vs = metrics["vs_unaided"]
        console.print(f"vs unaided ({vs['unaided']['driver']}): {vs['verdict']}, {vs['reason']}")
    for shadow_name, shadow in metrics.get("shadows", {}).items():
        quality = shadow["warning_quality"]
        console.print(
            f"shadow {shadow_name}: first warning {shadow['first_warning_t_s']} s, "
            f"flip-flops {quality['flip_flops']}, nuisance {quality['nuisance_s']} s, "
            f"green at red {quality['green_at_red_s']} s, "
            f"missed {quality['missed']} (files in {out_dir / 'shadow' / shadow_name})"
        )
    verdict = "[green]accepted[/]" if acceptance["passed"] else "[red]not accepted[/]"
    console.print(f"{verdict}; files in {out_dir}")
    return 0 if acceptance["passed"] else 1
