"""Replay a run folder in plain sumo and compare the ego with the run's `trajectory.csv`.

A run folder replays itself (`hil.sim.sumo`, `scenario.sumocfg`): this runs that config in
the `sumo` binary, only reading through TraCI (no command changes what SUMO does), and reads
per step the ego's x along its route and the state of its signal, the two things a replay must
reproduce, and the vehicle ahead of the ego. The folder may have been copied anywhere:
nothing outside it is used.

The replayed ego's route holds only the edges it drove (SUMO's fcd-replay builds it from the
recording), so SUMO finds its leader only on those: the lead is compared while it is before
the stop bar.

    python -m hil.recordings.sumo_replay RUN_DIR

prints the largest differences against RUN_DIR/trajectory.csv.
"""

from __future__ import annotations

import os
import uuid
from dataclasses import dataclass
from pathlib import Path

import sumolib
import traci

from hil.sim.sumo import EGO_ID, REPLAY_CFG_FILE, EgoRoute, phase_of
from hil.sim.trajectory import read_trajectory
from hil.world.geometry import load_geometry
from hil.world.network import sumo_env_vars
from hil.world.reference import TLS_ID
from rlrws.common.input_errors import OneLineParser


@dataclass(frozen=True, slots=True)
class ReplayedStep:
    """The ego after one replayed step (`t_s` as in trajectory.csv); `x_m` None off its route."""

    t_s: float
    x_m: float | None
    signal: str
    lead_x_m: float | None  # the rear of the vehicle ahead, as trajectory.csv has it


@dataclass(frozen=True, slots=True)
class ReplayComparison:
    """How far a replay is from the run: steps compared, position and signal mismatches."""

    steps: int
    max_x_error_m: float
    max_lead_x_error_m: float  # over the steps with a lead (before the bar) in both
    lead_mismatches: tuple[float, ...]  # t_s of each step with a lead in only one of them
    signal_mismatches: tuple[float, ...]  # t_s of each step whose signal differs
    missing: tuple[float, ...]  # t_s of trajectory rows without the ego in the replay


def replay_ego(run_dir: Path, end_s: float) -> list[ReplayedStep]:
    """Run `run_dir/scenario.sumocfg` in sumo up to `end_s`; the ego at every step it is in."""
    net_files = sorted(run_dir.glob("*.net.xml"))
    if len(net_files) != 1:
        raise FileNotFoundError(f"{run_dir}: expected one .net.xml, found {len(net_files)}")
    geometry = load_geometry(net_files[0])
    label = f"replay-{uuid.uuid4().hex}"
    os.environ.update(sumo_env_vars())
    cmd = [sumolib.checkBinary("sumo"), "-c", str(run_dir / REPLAY_CFG_FILE), "--no-step-log"]
    traci.start(cmd, label=label)
    conn = traci.getConnection(label)
    out: list[ReplayedStep] = []
    route: EgoRoute | None = None
    link = 0
    try:
        while conn.simulation.getTime() < end_s - 1e-6:
            conn.simulationStep()
            if EGO_ID not in conn.vehicle.getIDList():
                continue
            if route is None:
                lane = geometry.ingress_lane(conn.vehicle.getLaneID(EGO_ID))
                route = EgoRoute.of(conn, lane.lane_id)
                link = next(lk.link_index for lk in lane.links if lk.direction == "s")
            state = conn.trafficlight.getRedYellowGreenState(TLS_ID)
            x_m = route.x_m(EGO_ID)
            found = conn.vehicle.getLeader(EGO_ID, 2000.0)
            lead_x_m = None
            if x_m is not None and found and found[0]:
                lead_x_m = x_m + found[1] + conn.vehicle.getMinGap(EGO_ID)
            signal = str(phase_of(state[link]))
            out.append(ReplayedStep(conn.simulation.getTime(), x_m, signal, lead_x_m))
    finally:
        conn.close()
    return out


def compare(run_dir: Path) -> ReplayComparison:
    """Replay `run_dir` and compare the ego, step by step, with its `trajectory.csv`."""
    rows = read_trajectory(run_dir / "trajectory.csv")
    replayed = {round(s.t_s, 1): s for s in replay_ego(run_dir, rows[-1].t_s if rows else 0.0)}
    errors, lead_errors = [], []
    mismatches, lead_mismatches, missing = [], [], []
    for row in rows:
        step = replayed.get(round(row.t_s, 1))
        if step is None or step.x_m is None:
            missing.append(row.t_s)
            continue
        errors.append(abs(step.x_m - row.x_m))
        if step.signal != row.signal:
            mismatches.append(row.t_s)
        if row.lead_x_m is not None and row.lead_x_m >= 0.0:
            continue  # past the bar: beyond the replayed ego's route (module docstring)
        if row.lead_x_m is not None and step.lead_x_m is not None:
            lead_errors.append(abs(step.lead_x_m - row.lead_x_m))
        elif row.lead_x_m is not None or step.lead_x_m is not None:
            lead_mismatches.append(row.t_s)
    return ReplayComparison(
        steps=len(errors),
        max_x_error_m=max(errors, default=0.0),
        max_lead_x_error_m=max(lead_errors, default=0.0),
        lead_mismatches=tuple(lead_mismatches),
        signal_mismatches=tuple(mismatches),
        missing=tuple(missing),
    )


def main(argv: list[str] | None = None) -> int:
    parser = OneLineParser(prog="python -m hil.recordings.sumo_replay", description=__doc__)
    parser.add_argument("run_dir", type=Path, help="a run's folder (rlrws-hil run --out DIR)")
    args = parser.parse_args(argv)
    result = compare(args.run_dir)
    print(f"{result.steps} steps compared with {args.run_dir / 'trajectory.csv'}")
    print(f"largest ego position difference: {result.max_x_error_m:.3f} m")
    print(f"largest lead position difference: {result.max_lead_x_error_m:.3f} m")
    for what, times in (
        ("the signal differs", result.signal_mismatches),
        ("a lead in only one of them", result.lead_mismatches),
        ("the ego missing from the replay", result.missing),
    ):
        print(f"{what}: {len(times)} steps {list(times[:5])}")
    failed = result.signal_mismatches or result.lead_mismatches or result.missing
    return 1 if failed else 0


if __name__ == "__main__":
    raise SystemExit(main())
