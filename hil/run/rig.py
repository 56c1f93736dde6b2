"""The closed loop: SUMO ground truth, the bus, the simulators and the unmodified warner.

`run_scenario` starts, for one run, its Zenoh hub (`python -m rlrws.bus.hub`, holding the
run's fresh credentials and the access control derived from the participant table:
`hil.run.hub`), then the recorder, `rsu-sim`, `obu-sim` and `rlrws-warner` as separate
processes through the entry points a user runs, each from a TOML config written into the run's
folder (`hil.run.launch`); the rig's node connects to the hub like every other process
(`hil.run.bus_session`). Every SUMO step (0.1 s) the closed loop (`hil.run.loop`) hands the
truth to the bus, which publishes it and advances the whole system to the step's time
(lockstep: a grant; realtime: the wall clock) and shows the driver the latest warning
delivered to the rig. The processes, their settings and their lockstep roles are the table of
`hil.run.participants`. With warner `none` (the SUMO default comparison) no process is
started: the ego's driver ignores every warning anyway. This module is the run's lifecycle:
its folder, its bus session's start and end, the write-up and the verdict in `run.json`. The
trajectory is `trajectory.partial.csv` until the run has ended well (`hil.writeup.run_folder`).
"""

from __future__ import annotations

import contextlib
import json
import time
import uuid
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from hil.faults.rig import RigFault
from hil.judge.metrics import RunInfo, run_checks, write_json
from hil.judge.oracle import Oracle
from hil.judge.vs_unaided import Outcome, Unaided, outcome_of
from hil.run.bus_session import BusSession, Closing, start_session
from hil.run.dut_command import DEFAULT_DUT_TIMEOUT_S, EXTERNAL, DutSilent, split_command
from hil.run.fault_control import build_rig_faults
from hil.run.hub import RunCredentials
from hil.run.launch import LaunchPlan, effective_scenario, plan_launch, run_table, write_world_files
from hil.run.loop import NoWarnings, WarningAges, WarningSource, run_loop
from hil.run.participants import (
    RECORDING_FILE,
    Mode,
    Participant,
    ParticipantSettingsError,
    RunContext,
    batches_for,
)
from hil.run.processes import Launcher, ProcessDied
from hil.run.unaided import UnaidedCache, UnaidedError
from hil.scenarios.model import Scenario
from hil.scenarios.warners import NO_WARNER, check_warner
from hil.sim.drivers import Driver, make_driver
from hil.sim.sumo import SumoWorld
from hil.sim.trajectory import TrajectoryRow, TrajectoryWriter
from hil.suite.progress import StepProgress
from hil.writeup.run_folder import (
    PARTIAL_TRAJECTORY_FILE,
    Status,
    claim_run_folder,
    clear_earlier_run,
    complete_trajectory,
    discard_write_up,
    write_run_json,
)
from rlrws.bus.config import free_port
from rlrws.bus.lockstep import LockstepError


class RigError(RuntimeError):
    """A run could not be carried out (a process died, the bus stalled, bad settings)."""


CanToolsReady = Callable[[str, str, dict[str, Path]], None]
"""Told `(endpoint, run_id, {tool: credentials file})` once a run's credentials are written,
before its hub starts (`run_scenario`'s `can_tools`)."""


@dataclass(frozen=True, slots=True)
class RunOptions:
    """How one run is carried out beside its scenario (`run_scenario`'s keywords, which say
    what each one does): the warner's own CPU while it starts, the shadow warners, the
    recorder, the figure, an external warner's command and silence limit, the launcher, the
    recording's decoded channels, the live view in Foxglove."""

    dut_core: bool = True
    shadows: tuple[str, ...] = ()
    record: bool = True
    figure: bool = True
    warner_cmd: str | None = None
    dut_timeout_s: float = DEFAULT_DUT_TIMEOUT_S
    launcher: Launcher | None = None
    unaided: Unaided | None = None
    decode: bool = False
    foxglove_port: int | None = None
    display_port: int | None = None
    can_tools: tuple[str, ...] = ()
    on_can_tools: CanToolsReady | None = None
    progress: StepProgress | None = None


@dataclass
class RunResult:
    """What a run left: its verdict and where its files are. `ok` False means it did not run
    to the end (the error says why); a run that ran but failed its checks is `ok`."""

    ok: bool
    out_dir: Path
    metrics: dict[str, Any] = field(default_factory=dict)
    error: str | None = None
    wall_s: float = 0.0
    pacing_error_ms: list[float] = field(default_factory=list)
    placement: dict[str, Any] = field(default_factory=dict)
    """The CPU placement, as in timing.json (`hil.run.cpus.DutCore.summary`), and whether this
    project's processes were forks of a zygote (`warm_start`); {} without a bus."""
    refused: dict[str, int] = field(default_factory=dict)
    """What the hub refused (`rlrws.bus.hub.refusals`: `auth_failed`); {} without a bus."""
    outcome: Outcome | None = None
    """What the run came to for a comparison with its unaided run (`hil.judge.vs_unaided`)."""


def run_scenario(
    scenario: Scenario,
    *,
    warner: str,
    driver: str | None,
    mode: str,
    seed: int | None,
    out_dir: Path,
    dut_core: bool = True,
    shadows: Sequence[str] = (),
    warner_settings: Mapping[str, Any] | None = None,
    record: bool = True,
    figure: bool = True,
    warner_cmd: str | None = None,
    dut_timeout_s: float = DEFAULT_DUT_TIMEOUT_S,
    launcher: Launcher | None = None,
    unaided: UnaidedCache | bool = True,
    decode: bool = False,
    foxglove_port: int | None = None,
    display_port: int | None = None,
    can_tools: Sequence[str] = (),
    on_can_tools: CanToolsReady | None = None,
    progress: StepProgress | None = None,
) -> RunResult:
    """Run one scenario end to end and write its files into `out_dir`.

    The folder is the run's alone while it runs (`hil.writeup.run_folder`: RunFolderInUse at once if
    another run holds it) and says how the run ended in `run.json`, also when this raises.
    `dut_core`: the warner has a CPU core to itself until it is ready (`hil.run.cpus`).
    `shadows`: registered warners that run beside it on the same bus inputs as processes of
    their own (`hil.run.participants.shadow`); their warnings are recorded, scored and drawn, never
    shown to the driver.
    `warner_settings`: overrides of the warner's settings, merged into the scenario's.
    `record` False: no recorder process and no `recording.mcap` (a campaign that keeps no
    MCAP); the recorder observes from outside the lockstep barrier, so nothing else changes.
    `figure` False: no figure.png (a campaign draws only its worst runs' figures, afterwards).
    `warner_cmd`: a command that runs as the warner under test instead (`hil.run.dut_command`;
    `warner` is then only its label); it fails the run once it is silent for `dut_timeout_s`.
    `launcher`: starts the run's processes of this project warm (`hil.run.zygote`, a campaign's);
    None: each is its command, executed. A restart by a process fault is always executed.
    `unaided`: a run with a warner gets `vs_unaided` in metrics.json against its paired
    unaided run, from this cache (True: the default cache; `hil.run.unaided`), run first if
    the cache lacks it; False: no pairing.
    `decode`: `recording.mcap` gets its decoded channels and GNSS fixes before this returns,
    so Foxglove opens it as it is; False: it keeps its raw frames only, and whoever needs the
    views adds them on first use (`rlrws.bus.recording_views.ensure_decoded`,
    `rlrws-record --decode-from`).
    `foxglove_port`: the recorder serves the run live to Foxglove on ws://127.0.0.1:PORT
    (`rlrws.bus.foxglove_live`), with the recording's channels; None: no live view.
    ValueError without a recorder (`record` False, warner `none`).
    `display_port`: the browser display (`rlrws-display`) watches the run from outside the
    barrier, serving on this port of 127.0.0.1 with read-only rights on the bus
    (`hil.run.display_process`); None: no display. ValueError for a run without a warner
    (no bus).
    `can_tools`: users for python-can tools (`can.logger`, `can.viewer`) that read the
    vehicle CAN of the run, with credentials of their own; `on_can_tools` is told where and how
    they connect once the credentials are written (`CanToolsReady`). They watch from outside
    the barrier: a lockstep run does not wait for them.
    `progress`: told how far the closed loop has come, once a simulated second, with the
    status of the warning shown (`hil.run.loop.run_loop`)."""
    warner = _checked_warner(mode, warner, warner_cmd, shadows)
    if foxglove_port is not None and (not record or warner == NO_WARNER):
        raise ValueError("the live view in Foxglove is the recorder's: a run without one has none")
    if display_port is not None and warner == NO_WARNER:
        raise ValueError("a run without a warner has no bus: there is nothing to display")
    if can_tools and warner == NO_WARNER:
        raise ValueError("a run without a warner has no bus: no CAN for a tool to read")
    sc = effective_scenario(scenario, warner=warner, driver=driver, seed=seed)
    if warner_settings:
        sc = sc.with_warner_settings(warner_settings)
    out_dir = Path(out_dir)
    lock = claim_run_folder(out_dir)
    identity = {
        "scenario": sc.name,
        "warner": warner,
        "driver": sc.driver.name,
        "mode": mode,
        "seed": sc.seed,
        "shadows": list(shadows),
        **({"warner_cmd": warner_cmd} if warner_cmd is not None else {}),
    }
    try:
        clear_earlier_run(out_dir)
        (out_dir / RECORDING_FILE).unlink(missing_ok=True)
        pair = _unaided_pair(sc, warner, unaided)
        options = RunOptions(
            dut_core,
            tuple(shadows),
            record,
            figure,
            warner_cmd,
            dut_timeout_s,
            launcher,
            pair,
            decode,
            foxglove_port,
            display_port,
            tuple(can_tools),
            on_can_tools,
            progress,
        )
        result = _run(sc, warner, mode, out_dir, options)  # type: ignore[arg-type]
        if pair is not None:  # the cache entry: run.json's, as it changes with the code
            identity["unaided_key"] = pair.key
        write_run_json(out_dir, *_verdict(result), **identity, bus_refused=result.refused)
        return result
    except BaseException as exc:
        reason = "interrupted" if isinstance(exc, KeyboardInterrupt) else f"the rig raised: {exc!r}"
        with contextlib.suppress(OSError):  # a full disk must not hide why the run ended
            discard_write_up(out_dir)
            write_run_json(out_dir, "error", reason, **identity)
        raise
    finally:
        lock.release()


def _unaided_pair(sc: Scenario, warner: str, cache: UnaidedCache | bool) -> Unaided | None:
    """The effective scenario's unaided run (None for a run without a warner, or unpaired)."""
    if warner == NO_WARNER or cache is False:
        return None
    return (cache if isinstance(cache, UnaidedCache) else UnaidedCache()).get(sc, _run_unaided)


def _run_unaided(unaided: Scenario, out_dir: Path) -> Outcome:
    """The unaided scenario run in `out_dir`: SUMO alone, lockstep, no recording or figure."""
    result = run_scenario(
        unaided,
        warner=NO_WARNER,
        driver=None,
        mode="lockstep",
        seed=None,
        out_dir=out_dir,
        record=False,
        figure=False,
        unaided=False,
    )
    if not result.ok or result.outcome is None:
        raise UnaidedError(f"the unaided run of {unaided.name} failed: {result.error}")
    return result.outcome


def _checked_warner(mode: str, warner: str, warner_cmd: str | None, shadows: Sequence[str]) -> str:
    """The run's warner (a command's label: `EXTERNAL`), ValueError before anything is
    written for a bad mode, warner, command or shadow."""
    if mode not in ("lockstep", "realtime"):
        raise ValueError(f"mode must be 'lockstep' or 'realtime', got {mode!r}")
    if warner_cmd is not None:
        split_command(warner_cmd)
        warner = EXTERNAL
    else:
        check_warner(warner)
    for name in shadows:
        check_warner(name, allow_none=False)
    if shadows and warner == NO_WARNER:
        raise ValueError("shadow warners run beside a warner: the run's warner is none")
    if len(set(shadows)) != len(shadows):
        raise ValueError(f"a shadow warner is named twice: {list(shadows)}")
    return warner


def _verdict(result: RunResult) -> tuple[Status, str]:
    """run.json's status and reason of a run that returned."""
    if not result.ok:
        return "error", result.error or "no reason given"
    checks = result.metrics.get("acceptance", {}).get("checks", [])
    failed = [c["name"] for c in checks if not c["passed"]]
    if failed:
        return "failed", f"acceptance failed: {', '.join(failed)}"
    return "passed", f"all {len(checks)} acceptance checks passed"


def _run(sc: Scenario, warner: str, mode: Mode, out_dir: Path, options: RunOptions) -> RunResult:
    """`run_scenario` in a folder it holds, cleared of an earlier run's results."""
    drv = make_driver(sc.driver.name, sc.driver.params)
    info = RunInfo(sc.name, warner, sc.driver.name, mode, sc.seed)
    started = time.monotonic()
    oracle = Oracle()
    rows: list[TrajectoryRow] = []
    ages = WarningAges()
    bus: BusSession | None = None
    error: str | None = None
    closing: Closing | None = None
    metrics: dict[str, Any] = {}
    placement: dict[str, Any] | None = None
    codes: dict[str, int | None] = {}
    try:
        with SumoWorld(
            sc,
            out_dir,
            ego_obeys_signals=drv.obeys_signals,
            ego_driving=drv.sumo_driving,
            start=False,
        ) as world:
            try:
                if warner != NO_WARNER:  # the processes boot while SUMO starts
                    bus = _start_bus(sc, world, mode, out_dir, options)
                rows = _closed_loop(sc, world, bus, drv, oracle, ages, out_dir, options.progress)
            except (ProcessDied, LockstepError, ConnectionError, DutSilent) as err:
                error = f"{type(err).__name__}: {err}"
                if bus is not None and not bus.hub.alive():  # every node lost it: the cause
                    error = f"ProcessDied: {bus.hub.died()}"
            finally:
                if bus is not None:
                    closing = Closing(bus)
        if error is None:  # written while the children exit
            placement = (
                {**bus.dut_core.summary(), "warm_start": options.launcher is not None}
                if bus is not None
                else None
            )
            metrics = _write_up(sc, out_dir, rows, oracle, ages, info, bus, placement, options)
    finally:
        try:
            codes = closing.codes() if closing is not None else {}
        finally:
            bad = {n: c for n, c in codes.items() if c not in (0, None)}
            ended_badly = error is not None or bool(bad)
            _close_recording(out_dir / RECORDING_FILE, decode=options.decode or ended_badly)
    if bad and error is None:
        error = f"processes exited with errors: {bad}"
    if error is not None:
        discard_write_up(out_dir)
    else:
        complete_trajectory(out_dir)
    result = _result(out_dir, bus, metrics, placement, error, time.monotonic() - started)
    if result.ok:
        result.outcome = outcome_of(metrics, rows, oracle.result())
    return result


def _close_recording(recording: Path, *, decode: bool) -> None:
    """The recording once every process has exited: its decoded channels added if `decode`
    (asked for, or a run that did not run to the end: the one its user opens to see why), else
    left raw (decoded on first use, `rlrws.bus.recording_views.ensure_decoded`) unless its
    recorder was killed: a torn file is decoded as far as it goes, which makes it whole and
    indexed again."""
    if not recording.exists():
        return
    # imported here: the decoders are no part of a run's start
    from rlrws.bus.recording_views import add_decoded_channels, is_whole

    if decode or not is_whole(recording):
        add_decoded_channels(recording)


def _closed_loop(
    sc: Scenario,
    world: SumoWorld,
    bus: BusSession | None,
    drv: Driver,
    oracle: Oracle,
    ages: WarningAges,
    out_dir: Path,
    progress: StepProgress | None,
) -> list[TrajectoryRow]:
    """SUMO started, the bus session ready, the closed loop run to the scenario's end."""
    world.start()
    if bus is not None:
        bus.wait_ready()
    source: WarningSource = bus if bus is not None else NoWarnings()
    with TrajectoryWriter(out_dir / PARTIAL_TRAJECTORY_FILE) as writer:  # until the run ends
        return run_loop(world, sc.duration_s, source, drv, oracle, writer, ages, progress)


def _write_up(
    sc: Scenario,
    out_dir: Path,
    rows: list[TrajectoryRow],
    oracle: Oracle,
    ages: WarningAges,
    info: RunInfo,
    bus: BusSession | None,
    placement: dict[str, Any] | None,
    options: RunOptions,
) -> dict[str, Any]:
    """The run's metrics.json, warnings.csv, timing.json, figure and (realtime) pacing.json;
    returns the metrics."""
    # imported here, after the run: the figures (matplotlib) and the judges' statistics are
    # no part of what a cold run needs before its first grant
    from hil.writeup.run_report import finish_run

    realtime = info.mode == "realtime"
    metrics = finish_run(
        out_dir,
        rows,
        bus.inbox.records if bus is not None else [],
        oracle.result(),
        info,
        run_checks(sc.acceptance, realtime_warner=realtime and bus is not None),
        placement=placement,
        shadows={n: box.records for n, box in bus.shadows.items()} if bus else {},
        warning_ages_s=ages.ages_s,
        faults=sc.fault_specs(),
        figure=options.figure,
        unaided=options.unaided,
        predictions=bus.predictions.records if bus is not None else (),
        truths=bus.truths if bus is not None else None,
    )
    if bus is not None and bus.faults is not None:
        metrics = _add_rig_faults(out_dir, metrics, bus)
    if realtime:
        _write_pacing(out_dir, bus.pacing_ms if bus is not None else [])
    return metrics


def _result(
    out_dir: Path,
    bus: BusSession | None,
    metrics: dict[str, Any],
    placement: dict[str, Any] | None,
    error: str | None,
    wall_s: float,
) -> RunResult:
    """What `_run` returns: its error, or its metrics and the CPU placement."""
    pacing_ms = bus.pacing_ms if bus is not None else []
    refused = bus.refused if bus is not None else {}
    if error is not None:
        return RunResult(
            False, out_dir, error=error, wall_s=wall_s, pacing_error_ms=pacing_ms, refused=refused
        )
    return RunResult(
        True,
        out_dir,
        metrics=metrics,
        wall_s=wall_s,
        pacing_error_ms=pacing_ms,
        placement=placement or {},
        refused=refused,
    )


def _start_bus(
    scenario: Scenario, world: SumoWorld, mode: Mode, out_dir: Path, options: RunOptions
) -> BusSession:
    """The run's bus session: its table planned (every config validated before anything
    starts), its credentials written, then the hub, the processes and the rig's node."""
    run_id = f"{scenario.name}-{uuid.uuid4().hex[:8]}"
    port = free_port()
    epoch_unix_s = time.time() + 4.0 if mode == "realtime" else 0.0
    table = run_table(
        scenario,
        record=options.record,
        shadows=options.shadows,
        warner_cmd=options.warner_cmd,
        display_port=options.display_port,
    )
    credentials = RunCredentials.write(table, run_id, can_readers=options.can_tools)
    try:
        if options.on_can_tools is not None and options.can_tools:
            tools = {tool: credentials.files[tool] for tool in options.can_tools}
            options.on_can_tools(f"tcp/127.0.0.1:{port}", run_id, tools)
        ctx = RunContext(
            scenario,
            mode,
            run_id,
            port,
            epoch_unix_s,
            out_dir,
            credentials.dir,
            lockstep_batches=batches_for(table),
            foxglove_port=options.foxglove_port,
        )
        plan, rig_faults = _prepare(table, ctx, world)
    except BaseException:
        credentials.remove()
        raise
    return start_session(
        ctx,
        table,
        plan,
        credentials,
        rig_faults,
        shadows=options.shadows,
        dut_core=options.dut_core,
        launcher=options.launcher,
        command_timeout_s=options.dut_timeout_s if options.warner_cmd is not None else None,
    )


def _prepare(
    table: tuple[Participant, ...], ctx: RunContext, world: SumoWorld
) -> tuple[LaunchPlan, list[RigFault]]:
    """The launch plan, the rig's own faults and the world's files, in the run's config
    folder; RigError for settings or faults the run cannot have."""
    cfg_dir = ctx.out_dir / "config"
    try:
        plan = plan_launch(table, ctx, cfg_dir)
    except ParticipantSettingsError as err:
        raise RigError(str(err)) from None
    try:
        rig_faults = build_rig_faults(ctx.faults, ctx.mode)
    except ValueError as err:  # FaultsNotInLockstep, FaultError
        raise RigError(str(err)) from None
    write_world_files(ctx, world.geometry, cfg_dir)
    return plan, rig_faults


def _add_rig_faults(out_dir: Path, metrics: dict[str, Any], bus: BusSession) -> dict[str, Any]:
    """metrics.json with `rig_faults`: what each of the rig's own faults did and measured
    (a restart's blind time: `blind_s`), from when the warnings reached the rig."""
    assert bus.faults is not None
    metrics = {**metrics, "rig_faults": bus.faults.reports(bus.arrivals_s())}
    write_json(out_dir / "metrics.json", metrics)
    return metrics


def _write_pacing(out_dir: Path, pacing_ms: list[float]) -> None:
    arr = np.asarray(pacing_ms) if pacing_ms else np.zeros(1)
    body = {
        "pacing_error_ms_p50": round(float(np.percentile(arr, 50)), 3),
        "pacing_error_ms_p99": round(float(np.percentile(arr, 99)), 3),
        "pacing_error_ms_max": round(float(arr.max()), 3),
        "steps": len(pacing_ms),
    }
    (out_dir / "pacing.json").write_text(json.dumps(body, indent=1, sort_keys=True) + "\n")
