"""The ground truth: one scenario in SUMO (libsumo, 0.1 s steps), read out as `Truth` per step.

libsumo runs in this process and allows one simulation at a time: a second `SumoWorld` while
one is open raises. The ego's speed mode lets it run red lights (the paper's modification),
except for a driver that obeys signals (its class's `obeys_signals`, sumo-default's) and at a
step its driver sees the light (`Driver.sees_signal`, `apply_ego_accel`). Positions
along the ego's approach are front-bumper metres relative to the ego's stop bar (negative before
it), the warner's frame. Besides the inputs it loads, a world writes a replay of itself into its
folder (`scenario.sumocfg`, see `_write_replay`): plain sumo or sumo-gui, opened from any copy of
the folder, shows the run's signal program and vehicles, the ego on its recorded trajectory.
"""

from __future__ import annotations

import math
import os
import shutil
from dataclasses import dataclass, field
from datetime import timedelta
from pathlib import Path
from typing import Any
from xml.sax.saxutils import quoteattr

from hil.scenarios.flows import FlowVehicle, flow_ids, flow_vehicles
from hil.scenarios.model import KraussParams, Scenario
from hil.scenarios.signal import GroupTimeline
from hil.sim.drivers import SumoDriving, obeys_signals
from hil.world.geometry import load_geometry
from hil.world.network import build_network, sumo_env_vars
from hil.world.reference import EGO_LEG, EGO_ROUTE, LEGS, TLS_ID, through_route
from rlrws.common.types import Phase
from rlrws.messages.geometry import WorldGeometry
from rlrws.messages.truth import (
    CollisionTruth,
    LeadTruth,
    SignalGroupTruth,
    SignalTruth,
    VehiclesTruth,
    VehicleTruth,
)

STEP_S = 0.1
EGO_ID = "ego"
PROGRAM_ID = "scenario"
EGO_FCD_FILE = "ego.fcd.xml"  # the ego's trajectory as SUMO records it during the run
REPLAY_CFG_FILE = "scenario.sumocfg"
REPLAY_ROUTE_FILE = "replay.rou.xml"  # the other vehicles; the ego comes from EGO_FCD_FILE
REPLAY_TYPES_FILE = "replay.types.add.xml"  # fcd-replay needs the ego's vType before routes

# LC2013 settings of the replay's vTypes: no lane change of any kind. The run keeps every
# vehicle in its lane through TraCI (lane change mode 0), which a plain sumo has not.
_KEEP_LANE = {"lcStrategic": -1, "lcCooperative": -1, "lcSpeedGain": 0, "lcKeepRight": 0}

# SUMO speed mode bits: 0 safe speed, 1 max accel, 2 max decel, 3 right of way, 4 brake hard
# for red, 5 disregard right of way inside the junction.
SPEED_MODE_DEFAULT = 0b11111  # Krauss obeys everything, including the light
SPEED_MODE_KRAUSS_RUN_RED = 0b00111  # Krauss keeps its lead, limits and speed limit, not lights
SPEED_MODE_COMMAND_SAFE_GAP = 0b00001  # a commanded speed, capped at the safe speed behind the lead
SPEED_MODE_COMMAND_RAW = 0b00000  # a commanded speed, exactly
SPEED_MODE_COMMAND_BY_LIGHT = 0b10001  # a commanded speed, capped at the safe speed: the lead
# and (bit 4) the red light, or a yellow the ego can stop for, ahead

_SUMO_STATE = {"G": Phase.GREEN, "g": Phase.GREEN, "y": Phase.YELLOW, "Y": Phase.YELLOW}
_RED = set("rRsu")

_active: SumoWorld | None = None


class SumoWorldError(RuntimeError):
    """The scenario cannot run in SUMO (bad placement, failed insertion, second instance)."""


@dataclass(frozen=True, slots=True)
class Truth:
    """Everything SUMO knows at `t_s` (scenario seconds): what the rig publishes on
    `P/truth/signal` and `P/truth/vehicles`, and what only the rig judges by (`ego_signal`)."""

    t_s: float
    utc: str
    ego: VehicleTruth | None
    ego_signal: Phase  # the ego lane's through link in SUMO: what the oracle judges
    lead: LeadTruth | None
    vehicles: tuple[VehicleTruth, ...]  # every vehicle, the ego included
    signal_groups: dict[int, SignalGroupTruth]
    phase_index: int
    collisions: tuple[CollisionTruth, ...] = field(default=())

    def signal_message(self) -> SignalTruth:
        """The `P/truth/signal` sample."""
        return SignalTruth(
            t_s=self.t_s,
            utc=self.utc,
            tls_id=TLS_ID,
            phase_index=self.phase_index,
            ego_signal_group=EGO_LEG.signal_group,
            signal_groups=self.signal_groups,
        )

    def vehicles_message(self) -> VehiclesTruth:
        """The `P/truth/vehicles` sample."""
        return VehiclesTruth(
            t_s=self.t_s,
            utc=self.utc,
            ego_id=EGO_ID,
            ego=self.ego,
            lead=self.lead,
            vehicles=self.vehicles,
            collisions=self.collisions,
        )


def _vtype_xml(type_id: str, k: KraussParams, color: str, *, keep_lane: bool = False) -> str:
    attrs: dict[str, object] = {
        "id": type_id,
        "carFollowModel": "Krauss",
        "accel": k.accel_mps2,
        "decel": k.decel_mps2,
        "emergencyDecel": k.emergency_decel_mps2,
        "sigma": k.sigma,
        "tau": k.tau_s,
        "minGap": k.min_gap_m,
        "length": k.length_m,
        "maxSpeed": k.max_speed_mps,
        "speedFactor": k.speed_factor,
        "speedDev": 0,
        "color": color,
    }
    if k.drive_after_yellow_s is not None:
        attrs["jmDriveAfterYellowTime"] = k.drive_after_yellow_s
    if keep_lane:
        attrs.update(_KEEP_LANE)
    return "<vType " + " ".join(f"{a}={quoteattr(str(v))}" for a, v in attrs.items()) + "/>"


@dataclass(frozen=True, slots=True)
class EgoRoute:
    """The ego's approach route in a running SUMO (libsumo or traci): x along it, the frame
    of every `x_m` (front bumper, metres from the ego's stop bar, negative before it)."""

    traci: Any  # the libsumo or traci module
    stop_bar_pos_m: float  # the ego's ingress lane's length: its stop bar
    junction_len_m: float  # stop bar to the egress edge, through the junction

    @classmethod
    def of(cls, traci: Any, ingress_lane_id: str) -> EgoRoute:
        links = traci.lane.getLinks(ingress_lane_id)
        through = next(lk for lk in links if lk[0].startswith(EGO_ROUTE[1]))
        return cls(traci, traci.lane.getLength(ingress_lane_id), float(through[7]))

    def x_m(self, vid: str) -> float | None:
        """Vehicle `vid` along the ego's route; None when it is on another route."""
        veh = self.traci.vehicle
        road = veh.getRoadID(vid)
        if road == EGO_ROUTE[0]:
            return veh.getLanePosition(vid) - self.stop_bar_pos_m
        if road == EGO_ROUTE[1]:
            return self.junction_len_m + veh.getLanePosition(vid)
        if road.startswith(":") and tuple(veh.getRoute(vid)) == EGO_ROUTE:
            remaining = veh.getDrivingDistance(vid, EGO_ROUTE[1], 0.0)
            return self.junction_len_m - remaining
        return None


class SumoWorld:
    """One scenario in libsumo. Call `step()` each 0.1 s; command the ego in between."""

    def __init__(
        self,
        scenario: Scenario,
        out_dir: Path,
        *,
        ego_obeys_signals: bool | None = None,
        ego_driving: SumoDriving | None = None,
        build_dir: Path | None = None,
        start: bool = True,
    ) -> None:
        """Prepare the scenario's SUMO inputs and, unless `start` is False (then call
        `start()`: the rig boots its processes meanwhile), start libsumo. `ego_obeys_signals`
        None: as the scenario's driver's class says (`hil.sim.drivers.obeys_signals`).
        `ego_driving`: the driver's parameters for SUMO while it drives the ego (the driver's
        `sumo_driving`); None: the scenario's vType, deciding every step."""
        global _active
        if _active is not None:
            raise SumoWorldError(
                "libsumo runs one simulation per process: close the open SumoWorld first"
            )
        self.scenario = scenario
        self.out_dir = Path(out_dir)
        self.out_dir.mkdir(parents=True, exist_ok=True)
        self.ego_obeys_signals = (
            obeys_signals(scenario.driver.name) if ego_obeys_signals is None else ego_obeys_signals
        )
        self.ego_driving = ego_driving
        self.net_file = build_network(build_dir)
        self.geometry: WorldGeometry = load_geometry(self.net_file)
        self._ego_lane = self.geometry.ingress_lane(f"{EGO_LEG.ingress_edge}_{scenario.ego.lane}")
        self._ego_link = next(
            link.link_index for link in self._ego_lane.links if link.direction == "s"
        )
        self._signal_links = [  # each leg's group, its through link, its plan's timeline
            (
                leg.signal_group,
                next(
                    lk.link_index
                    for lk in self.geometry.ingress_lane(f"{leg.ingress_edge}_0").links
                    if lk.direction == "s"
                ),
                GroupTimeline(scenario.signal, leg.signal_group),
            )
            for leg in LEGS.values()
        ]
        self._ids = scenario.vehicle_ids()
        self._roles = {vid: v.role for vid, v in zip(self._ids, scenario.vehicles, strict=True)}
        self._roles[EGO_ID] = "ego"
        self._connected = {
            vid: v.connected for vid, v in zip(self._ids, scenario.vehicles, strict=True)
        }
        self._connected[EGO_ID] = scenario.ego.connected
        self._flow_vehicles = flow_vehicles(scenario.flows, scenario.seed, scenario.duration_s)
        for fv in self._flow_vehicles:
            self._roles[fv.id] = "flow"
            self._connected[fv.id] = fv.connected
        self._route_file, self._add_file = self._write_inputs()
        self._write_replay()
        self._closed = True  # until start()
        _active = self
        if start:
            self.start()

    def start(self) -> None:
        """Start the simulation (once)."""
        global _active
        if not self._closed or hasattr(self, "_traci"):
            raise SumoWorldError("this SumoWorld was started already")
        scenario = self.scenario
        os.environ.update(sumo_env_vars())  # libsumo's PROJ reads these at start
        import libsumo

        self._traci = libsumo
        try:
            libsumo.start(self._sumo_args())
        except Exception:
            _active = None
            raise
        self._closed = False
        try:
            self._init_signal()
            self._lengths: dict[str, float] = {}
            self._ego_seen = False
            self._ego_command: float | None = None
            self._commanded_mode: int | None = None
            self._action_step_s = STEP_S
            self._route = EgoRoute.of(libsumo, self._ego_lane.lane_id)
            self._pending: dict[str, float] = {EGO_ID: scenario.ego.depart_s}
            self._pending.update(
                {vid: v.depart_s for vid, v in zip(self._ids, scenario.vehicles, strict=True)}
            )
        except Exception:
            self.close()
            raise

    # -- inputs -------------------------------------------------------------------------------

    def _depart_pos(
        self, vid: str, leg: str, lane: int, distance_m: float, length_m: float
    ) -> float:
        lane_id = f"{LEGS[leg].ingress_edge}_{lane}"
        lane_len = self.geometry.ingress_lane(lane_id).length_m
        if distance_m > lane_len - length_m:
            raise SumoWorldError(
                f"vehicle {vid!r}: distance_to_stop_bar_m {distance_m} does not fit on {lane_id} "
                f"({lane_len:.1f} m long, vehicle {length_m} m)"
            )
        return lane_len - distance_m

    def _write_inputs(self) -> tuple[Path, Path]:
        """The run's route file (vTypes, routes, every vehicle) and signal program; the
        replay's route file (the same without the ego) and vTypes (lane keeping, see
        `_KEEP_LANE`), written from the same lines."""
        sc = self.scenario
        ego = sc.ego
        routes = [
            f'    <route id="r_{name}" edges="{" ".join(through_route(leg))}"/>'
            for name, leg in LEGS.items()
        ]
        types = [("vt_ego", ego.krauss, "0,200,0")]
        types += [
            (f"vt_{vid}", v.krauss, "255,200,0")
            for vid, v in zip(self._ids, sc.vehicles, strict=True)
        ]
        types += [
            (f"vt_{fid}", flow.krauss, "160,160,160")
            for fid, flow in zip(flow_ids(sc.flows), sc.flows, strict=True)
        ]
        pos = self._depart_pos(
            EGO_ID, "south", ego.lane, ego.distance_to_stop_bar_m, ego.krauss.length_m
        )
        entries: list[tuple[float, str, str]] = [
            (
                ego.depart_s,
                EGO_ID,
                f'<vehicle id="ego" type="vt_ego" route="r_south" depart="{ego.depart_s}" '
                f'departLane="{ego.lane}" departPos="{pos}" departSpeed="{ego.speed_mps}"/>',
            )
        ]
        for vid, v in zip(self._ids, sc.vehicles, strict=True):
            pos = self._depart_pos(vid, v.leg, v.lane, v.distance_to_stop_bar_m, v.krauss.length_m)
            entries.append(
                (
                    v.depart_s,
                    vid,
                    f'<vehicle id="{vid}" type="vt_{vid}" route="r_{v.leg}" depart="{v.depart_s}" '
                    f'departLane="{v.lane}" departPos="{pos}" departSpeed="{v.speed_mps}"/>',
                )
            )
        entries += [(fv.depart_s, fv.id, _flow_vehicle_xml(fv)) for fv in self._flow_vehicles]
        entries.sort(key=lambda e: (e[0], e[1]))
        route_file = self.out_dir / "scenario.rou.xml"
        _write_xml(
            route_file,
            "routes",
            routes + ["    " + _vtype_xml(*t) for t in types] + ["    " + e[2] for e in entries],
        )
        _write_xml(
            self.out_dir / REPLAY_ROUTE_FILE,
            "routes",
            routes + ["    " + e[2] for e in entries if e[1] != EGO_ID],
        )
        _write_xml(
            self.out_dir / REPLAY_TYPES_FILE,
            "additional",
            ["    " + _vtype_xml(*t, keep_lane=True) for t in types],
        )
        add_file = self.out_dir / "signal.add.xml"
        _write_xml(add_file, "additional", self._signal_program())
        return route_file, add_file

    def _signal_program(self) -> list[str]:
        """The scenario's program as a SUMO tlLogic. Its offset puts the program where the
        plan is at t = 0 (SUMO starts a program `-offset` into its cycle), as the run's
        `_init_signal` does through TraCI, so a replay without TraCI shows the same lights."""
        link_groups: dict[int, tuple[int, str]] = {}
        for lane in self.geometry.ingress:
            for link in lane.links:
                link_groups[link.link_index] = (link.signal_group, link.direction)
        n_links = max(link_groups) + 1
        phases = []
        plan = self.scenario.signal
        for states, duration in plan.steps():
            chars = []
            for index in range(n_links):
                sg, direction = link_groups[index]
                state = states[sg]
                if state is Phase.GREEN:
                    chars.append("g" if direction == "l" else "G")  # permissive left
                else:
                    chars.append("y" if state is Phase.YELLOW else "r")
            phases.append(f'        <phase duration="{duration}" state="{"".join(chars)}"/>')
        offset_s = (plan.cycle_s - plan.cycle_position_at_t0_s) % plan.cycle_s
        return [
            f'    <tlLogic id="{TLS_ID}" type="static" programID="{PROGRAM_ID}" '
            f'offset="{offset_s:g}">',
            *phases,
            "    </tlLogic>",
        ]

    def _shared_options(self) -> dict[str, str]:
        """SUMO options of the run that its replay shares: step, seed, collisions; with
        `ego_driving`, the ballistic update from the start (SUMO switches every vehicle to it
        itself, with a warning, once one has an action step longer than the step)."""
        options = {
            "step-length": str(STEP_S),
            "seed": str(self.scenario.seed),
            "collision.action": "warn",
            "collision.check-junctions": "true",
            "collision.mingap-factor": "0",
            "time-to-teleport": "-1",
        }
        if self.ego_driving is not None:
            options["step-method.ballistic"] = "true"
        return options

    def _sumo_args(self) -> list[str]:
        return [
            "sumo",
            "--net-file", str(self.net_file),
            "--route-files", str(self._route_file),
            "--additional-files", str(self._add_file),
            *(arg for name, v in self._shared_options().items() for arg in (f"--{name}", v)),
            "--no-step-log", "true",
            "--duration-log.disable", "true",
            "--fcd-output", str(self.out_dir / EGO_FCD_FILE),
            "--device.fcd.explicit", EGO_ID,
        ]  # fmt: skip

    def _write_replay(self) -> None:
        """`scenario.sumocfg`, self-contained in the run folder (the network copied beside it,
        every path relative): the run's signal program, its other vehicles driven by Krauss as
        in the run, and the ego moved along the trajectory SUMO recorded of it during the run
        (`ego.fcd.xml`, SUMO's fcd-replay device)."""
        net_copy = self.out_dir / self.net_file.name
        shutil.copyfile(self.net_file, net_copy)
        values = {
            "net-file": net_copy.name,
            "route-files": REPLAY_ROUTE_FILE,
            "additional-files": f"{REPLAY_TYPES_FILE},{self._add_file.name}",
            "device.fcd-replay.files": EGO_FCD_FILE,
            "device.fcd-replay.explicit": EGO_ID,
            "end": str(self.scenario.duration_s),
        }
        values.update(self._shared_options())
        lines = [f"    <{key} value={quoteattr(value)}/>" for key, value in values.items()]
        _write_xml(self.out_dir / REPLAY_CFG_FILE, "configuration", lines)

    def _init_signal(self) -> None:
        """Switch to the scenario's program and put it at the plan's position for t = 0."""
        tls = self._traci.trafficlight
        tls.setProgram(TLS_ID, PROGRAM_ID)
        index, end_s = self.scenario.signal.step_at(0.0)
        tls.setPhase(TLS_ID, index)
        tls.setPhaseDuration(TLS_ID, end_s)

    # -- stepping -----------------------------------------------------------------------------

    @property
    def time_s(self) -> float:
        return float(self._traci.simulation.getTime())

    def apply_ego_accel(self, accel_mps2: float | None, sees_signal: bool | None = None) -> bool:
        """Command the ego's acceleration over the next step (None: Krauss drives it), obeying
        the light if `sees_signal` (None: as `ego_obeys_signals`).

        The command is clamped to the ego's [-emergency decel, accel] and realised exactly
        (speed set to v + a * dt, not below 0); if the driver sees the light, it is capped at
        SUMO's safe speed, which stops for a red (or a yellow it can stop for) ahead, and so
        keeps the gap to the lead too. With `ego_driving`, SUMO decides every action step of
        it while it drives the ego and every step while the ego is commanded. Returns False
        when the ego is not in the network.
        """
        if accel_mps2 is not None and not math.isfinite(accel_mps2):
            raise ValueError(f"ego acceleration must be finite, got {accel_mps2}")
        if EGO_ID not in self._traci.vehicle.getIDList():
            return False
        sees = self.ego_obeys_signals if sees_signal is None else sees_signal
        veh = self._traci.vehicle
        if accel_mps2 is None:
            self._set_mode(SPEED_MODE_DEFAULT if sees else SPEED_MODE_KRAUSS_RUN_RED)
            if self.ego_driving is not None:
                self._set_action_step(self.ego_driving.action_step_s)
            veh.setSpeed(EGO_ID, -1.0)
            self._ego_command = None
            return True
        k = self.scenario.ego.krauss
        accel = min(max(accel_mps2, -k.emergency_decel_mps2), k.accel_mps2)
        if sees:
            self._set_mode(SPEED_MODE_COMMAND_BY_LIGHT)
        else:
            safe = self.scenario.ego.keep_safe_gap
            self._set_mode(SPEED_MODE_COMMAND_SAFE_GAP if safe else SPEED_MODE_COMMAND_RAW)
        if self.ego_driving is not None:
            self._set_action_step(STEP_S)
        veh.setSpeed(EGO_ID, max(0.0, veh.getSpeed(EGO_ID) + accel * STEP_S))
        self._ego_command = accel
        return True

    def _set_mode(self, mode: int) -> None:
        if mode != self._commanded_mode:
            self._traci.vehicle.setSpeedMode(EGO_ID, mode)
            self._commanded_mode = mode

    def _set_action_step(self, action_step_s: float) -> None:
        """The ego's action step from now on; its next decision one action step from now (a
        driver who takes over decides after its reaction time, keeping its acceleration)."""
        if abs(action_step_s - self._action_step_s) > 1e-9:
            self._traci.vehicle.setActionStepLength(EGO_ID, action_step_s, True)
            self._action_step_s = action_step_s

    def _enter_ego(self) -> None:
        """The ego has entered: the driver's SUMO parameters set (with `ego_driving`), Krauss
        drives it until the driver commands it."""
        self._ego_seen = True
        driving = self.ego_driving
        if driving is not None:
            veh = self._traci.vehicle
            if driving.emergency_decel_mps2 is not None:
                veh.setEmergencyDecel(EGO_ID, driving.emergency_decel_mps2)
            veh.setDecel(EGO_ID, driving.decel_mps2)
        self.apply_ego_accel(None)

    def step(self) -> Truth:
        """Advance 0.1 s and return the truth at the new time."""
        if self._closed:
            raise SumoWorldError("the SumoWorld is closed")
        self._traci.simulationStep()
        t_s = self.time_s
        present = set(self._traci.vehicle.getIDList())
        for vid, depart_s in list(self._pending.items()):
            if vid in present:
                del self._pending[vid]
                # Every scenario vehicle keeps its lane: both lanes go straight through, and a
                # Krauss ego overtaking its platoon would void the scenario.
                self._traci.vehicle.setLaneChangeMode(vid, 0)
            elif t_s >= depart_s + STEP_S - 1e-9:
                raise SumoWorldError(
                    f"SUMO could not insert vehicle {vid!r} at t = {depart_s} s (unsafe position "
                    "or speed next to another vehicle or the light); change its placement"
                )
        if self._flow_vehicles:  # a flow's vehicles keep their lanes too, from their entry
            for vid in self._traci.simulation.getDepartedIDList():
                if self._roles.get(vid) == "flow":
                    self._traci.vehicle.setLaneChangeMode(vid, 0)
        if EGO_ID in present and not self._ego_seen:
            self._enter_ego()
        return self._truth(t_s, present)

    def _vehicle(self, vid: str) -> VehicleTruth:
        t = self._traci
        x, y = t.vehicle.getPosition(vid)
        lon, lat = t.simulation.convertGeo(x, y)
        if vid not in self._lengths:
            self._lengths[vid] = t.vehicle.getLength(vid)
        return VehicleTruth(
            id=vid,
            role=self._roles.get(vid, "other"),
            connected=self._connected.get(vid, False),
            lat_deg=lat,
            lon_deg=lon,
            heading_deg=t.vehicle.getAngle(vid),
            speed_mps=t.vehicle.getSpeed(vid),
            accel_mps2=t.vehicle.getAcceleration(vid),
            lane_id=t.vehicle.getLaneID(vid),
            lane_pos_m=t.vehicle.getLanePosition(vid),
            x_m=self._route.x_m(vid),
            length_m=self._lengths[vid],
        )

    def _truth(self, t_s: float, present: set[str]) -> Truth:
        t = self._traci
        vehicles = tuple(self._vehicle(vid) for vid in sorted(present))
        ego = next((v for v in vehicles if v.id == EGO_ID), None)
        lead = None
        if ego is not None:
            found = t.vehicle.getLeader(EGO_ID, 2000.0)
            if found and found[0]:
                lead_id, gap = found
                lead = LeadTruth(
                    id=lead_id,
                    gap_m=gap + self.scenario.ego.krauss.min_gap_m,
                    speed_mps=t.vehicle.getSpeed(lead_id),
                )
        state = t.trafficlight.getRedYellowGreenState(TLS_ID)
        groups: dict[int, SignalGroupTruth] = {
            sg: timeline.truth(phase_of(state[link]), t_s)
            for sg, link, timeline in self._signal_links
        }
        collisions = tuple(
            CollisionTruth(collider=c.collider, victim=c.victim, kind=c.type)
            for c in t.simulation.getCollisions()
        )
        utc = self.scenario.utc_t0 + timedelta(seconds=t_s)
        return Truth(
            t_s=t_s,
            utc=utc.isoformat(),
            ego=ego,
            ego_signal=phase_of(state[self._ego_link]),
            lead=lead,
            vehicles=vehicles,
            signal_groups=groups,
            phase_index=t.trafficlight.getPhase(TLS_ID),
            collisions=collisions,
        )

    def close(self) -> None:
        """End the simulation; safe to call twice."""
        global _active
        if self._closed:
            if _active is self:
                _active = None  # prepared, never started
            return
        self._closed = True
        try:
            self._traci.close()
        finally:
            _active = None

    def __enter__(self) -> SumoWorld:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _flow_vehicle_xml(fv: FlowVehicle) -> str:
    """A flow's vehicle enters at the start of its lane (`base`) as fast as is safe there
    (`max`); one that cannot enter at its time waits, as in a SUMO `<flow>`."""
    return (
        f'<vehicle id="{fv.id}" type="vt_{fv.flow_id}" route="r_{fv.leg}" '
        f'depart="{fv.depart_s:.3f}" departLane="{fv.lane}" departPos="base" departSpeed="max"/>'
    )


def _write_xml(path: Path, root: str, lines: list[str]) -> None:
    path.write_text("\n".join([f"<{root}>", *lines, f"</{root}>"]) + "\n", encoding="utf-8")


def phase_of(char: str) -> Phase:
    """The phase a SUMO signal character shows."""
    if char in _SUMO_STATE:
        return _SUMO_STATE[char]
    return Phase.RED if char in _RED else Phase.UNKNOWN
