"""Model in the loop: one scenario in SUMO with the warner core called in this process.

No bus, no J2735, no processes: each SUMO step's truth is turned straight into the core's
observation types (`VehicleState`, `SignalTiming`), so an algorithm change can be judged in
seconds on the same scenarios, drivers and oracle the rig uses. What it keeps of the real
chain is what shapes the algorithm's inputs:

- the scenario's link (`scenario.link`, a `LinkSettings`), as the rig applies it to the V2X air
  and the GNSS fix: each step's truth goes through a `LinkEmulator` of it twice, once as the
  RSU's SPaT and once as the OBU's fix (the rig's two links of that setting). The SPaT the
  warner holds at time T is the truth of the last air delivery by T, the vehicle observations
  (ego fix, radar lead, connected vehicles) that of the last GNSS delivery by T, each stamped
  with its arrival time, as the warner process stamps a delivered message (so the core sees
  them as current, like in the rig). Latency, its distribution and jitter, loss (independent
  and burst), duplication, reordering and corruption all act; a corrupted copy counts as lost
  (the warner could not decode it) and a duplicate changes nothing. The random draws are MIL's
  own (one message per step on each link): the same link settings, not the rig's very losses;
  `[[faults]]` (windowed link faults included) are not applied;
- SPaT only within `v2x_range_m` of the bar, with the current phase and the next two (what
  rsu-sim's SpatBuilder carries); the lead only within `radar_range_m` and with radar on;
  connected vehicles (listed with `connected = true` or drawn by a flow) only on the ego's
  lane before the bar and within `v2v_range_m` of the ego, as the warner keeps those it
  matches from their BSMs;
- the process shell's timers: prediction every 0.2 s, warning every 1 s; the warning shown
  to the driver is the latest one, from the step after it was computed on.

What it leaves out (the rig's job): encoding, the link faults of `[[faults]]` and every other
fault, GNSS map matching, CAN quantisation, compute time; the radar lead and the connected
vehicles' BSMs come with the fix, so through the link's delay, where the rig's come undelayed
(CAN; the OBU's own BSMs). What it can see that the rig cannot: the core's traffic
prediction, scored against the truth (`MilRun.lead_errors_5s_m`: how far the lead the
prediction was made for was from its predicted position 5 s later). The loop itself (SUMO,
driver, oracle) is the rig's, `hil.run.loop`: MIL only brings its own warning source, the core
behind the scenario's link.
"""

from __future__ import annotations

import heapq
import itertools
import math
import sys
import tempfile
from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from hil.judge.oracle import Oracle, OracleResult
from hil.run.loop import run_loop
from hil.scenarios import ScenarioError, load_scenario
from hil.scenarios.model import DriverSpec, Scenario
from hil.scenarios.warners import check_warner
from hil.sim.drivers import Driver, make_driver
from hil.sim.sumo import STEP_S, SumoWorld, Truth
from hil.sim.warning import ReceivedWarning
from hil.world.reference import EGO_LEG
from rlrws.bus import keys
from rlrws.bus.link import LinkEmulator, LinkSettings
from rlrws.common.input_errors import OneLineParser
from rlrws.common.params import PAPER_MPC, PAPER_TRAFFIC, ColorBands
from rlrws.common.types import (
    PhaseEvent,
    SignalTiming,
    TrafficPrediction,
    VehicleState,
    WarningOutput,
)
from rlrws.core.protocol import WarnerCore, WarnerPlugin
from rlrws.core.registry import warner_names, warner_plugin, warner_settings
from rlrws.core.settings import WarnerSettings

PREDICT_PERIOD_S = PAPER_TRAFFIC.update_period_s
WARN_PERIOD_S = PAPER_MPC.update_period_s
"""The warner process's default timers (`WarnerAppSettings.predict_period_s`, `warn_period_s`),
which MIL runs the core on."""
LEAD_CHECK_AHEAD_S = 5.0
"""How far ahead the prediction of the lead is scored (half the paper's 10 s horizon)."""
SPAT_EVENTS = 3
"""Events per signal group in a SPaT: the current phase and the next two (rsu-sim's)."""
_EPS = 1e-6


@dataclass(frozen=True, slots=True)
class MilWarning:
    """One warning decision with the ego's truth at its time (one per second)."""

    t_s: float
    x_m: float | None
    speed_mps: float
    value: float
    color: str
    status: str
    reason: str
    held_x_m: float | None = None
    """Where the warner put the ego at the decision: its plan's first point (the fix it holds,
    moved on to now at its speed; it lags the truth by the fix's delay). None without a plan."""


@dataclass(frozen=True, slots=True)
class MilRun:
    """The oracle's verdict and the per-second warning log of one model-in-the-loop run."""

    scenario: str
    warner: str
    driver: str
    result: OracleResult
    warnings: tuple[MilWarning, ...]
    lead_errors_5s_m: tuple[float, ...] = ()
    """|predicted - true| position of the lead 5 s after each prediction that had one."""

    def first_warning_t_s(self, yellow_from: float = ColorBands().yellow_from) -> float | None:
        """Time of the first yellow-or-red warning (u >= yellow_from), as the metrics define."""
        return next((w.t_s for w in self.warnings if w.value >= yellow_from), None)


def timing_from_truth(truth: Truth, stamp_s: float) -> SignalTiming:
    """The ego's signal group as a SPaT carries it: current phase and the next ones."""
    group = truth.signal_groups[EGO_LEG.signal_group]
    events = [PhaseEvent(group.state, group.min_end_s, group.max_end_s, group.likely_end_s)]
    events += [PhaseEvent(e.state, e.end_s, e.end_s, e.end_s) for e in group.next]
    return SignalTiming(stamp_s, tuple(events[:SPAT_EVENTS]))


_SENT = b"\x00"
"""What MIL sends down a link for each truth: a copy that comes back otherwise was corrupted."""


class _Link:
    """One of the rig's links on MIL's truths: each truth sent is a message created at its
    time; what has arrived by a time is the last one delivered by then (in delivery order)."""

    def __init__(self, settings: LinkSettings, stream: str) -> None:
        self._emulator = LinkEmulator(settings, stream)
        self._in_flight: list[tuple[float, int, Truth]] = []  # (delivered at, order, truth)
        self._order = itertools.count()
        self.delivered: tuple[float, Truth] | None = None  # (arrival, truth)

    def send(self, truth: Truth) -> None:
        for data, at_s in self._emulator.apply(_SENT, truth.t_s):
            if data == _SENT:  # a corrupted copy would not decode: lost
                heapq.heappush(self._in_flight, (at_s, next(self._order), truth))

    def receive(self, now_s: float) -> tuple[float, Truth] | None:
        """The last truth delivered by now_s and its arrival time (None: none yet)."""
        while self._in_flight and self._in_flight[0][0] <= now_s + _EPS:
            at_s, _, truth = heapq.heappop(self._in_flight)
            self.delivered = (at_s, truth)
        return self.delivered


class _Observations:
    """What the warner holds at a time: the truths the scenario's link delivered by then, the
    SPaT over the air and the vehicles with the GNSS fix."""

    def __init__(self, scenario: Scenario, link: LinkSettings) -> None:
        self.scenario = scenario
        self._air = _Link(link, f"rsu-sim/{keys.V2X_AIR}")
        self._gnss = _Link(link, f"obu-sim/{keys.OBU_GNSS}")
        self.lead_id: str | None = None  # the lead handed to the warner by the last feed

    def push(self, truth: Truth) -> None:
        self._air.send(truth)
        self._gnss.send(truth)

    def feed(self, warner: WarnerCore, now_s: float) -> None:
        """Deliver what has arrived by now_s and hand the latest to the warner."""
        fix, spat = self._gnss.receive(now_s), self._air.receive(now_s)
        self.lead_id = None
        if fix is None or fix[1].ego is None or fix[1].ego.x_m is None:
            return
        arrived_s, truth = fix
        ego = truth.ego
        warner.observe_ego(VehicleState(arrived_s, ego.x_m, ego.speed_mps, ego.accel_mps2))
        sc = self.scenario
        lead = truth.lead
        if sc.lead_info == "radar" and lead is not None and lead.gap_m <= sc.radar_range_m:
            warner.observe_lead(VehicleState(arrived_s, ego.x_m + lead.gap_m, lead.speed_mps))
            self.lead_id = lead.id
        else:
            warner.observe_lead(None)
        warner.observe_connected(self._connected(truth, arrived_s))
        if spat is None:
            return
        spat_arrived_s, sent = spat
        if sent.ego is not None and sent.ego.x_m is not None and -sent.ego.x_m <= sc.v2x_range_m:
            warner.observe_signal(timing_from_truth(sent, spat_arrived_s))

    def _connected(self, truth: Truth, arrived_s: float) -> list[VehicleState]:
        ego = truth.ego
        assert ego is not None and ego.x_m is not None
        return sorted(
            (
                VehicleState(arrived_s, v.x_m, v.speed_mps, v.accel_mps2)
                for v in truth.vehicles
                if v.connected
                and v.id != ego.id
                and v.lane_id == ego.lane_id
                and v.x_m is not None
                and v.x_m < 0.0
                and abs(v.x_m - ego.x_m) <= self.scenario.v2v_range_m
            ),
            key=lambda v: v.x_m,
        )


def run_mil(
    scenario: Scenario | str,
    warner: str = "rlrws",
    driver: str | None = None,
    latency_s: float | None = None,
    settings: WarnerSettings | None = None,
    out_dir: Path | None = None,
) -> MilRun:
    """Run `scenario` (a Scenario, a built-in name or a TOML path) with the warner in-process.

    `driver` replaces the scenario's driver (None: the scenario's own, with its params);
    `latency_s` replaces its link's latency (None: the scenario's link as it is);
    `settings` replaces the warner's settings (default: the scenario's `warner_settings`; its
    algorithm must be `warner`); SUMO's input files go to `out_dir` (a temporary folder when
    None).
    """
    sc = load_scenario(scenario) if isinstance(scenario, str | Path) else scenario
    plugin = warner_plugin(check_warner(warner, allow_none=False))
    link = sc.link
    if latency_s is not None:
        link = LinkSettings.model_validate({**link.model_dump(), "latency_s": latency_s})
    settings = warner_settings(settings or {**sc.warner_settings, "algorithm": warner})
    if settings.algorithm != warner:
        raise ValueError(f"settings.algorithm is {settings.algorithm!r}, the run's is {warner!r}")
    if driver is not None and driver != sc.driver.name:
        sc = sc.model_copy(update={"driver": DriverSpec(name=driver)})
    drv = make_driver(sc.driver.name, sc.driver.params)
    core = plugin.build(settings)
    core.prepare()
    if out_dir is None:
        with tempfile.TemporaryDirectory(prefix=f"mil-{sc.name}-") as tmp:
            return _loop(sc, plugin, drv, core, link, Path(tmp))
    return _loop(sc, plugin, drv, core, link, Path(out_dir))


class _CoreSource:
    """MIL's warning source: the core fed the truth behind the scenario's link on the warner
    process's timers (prediction every 0.2 s, warning every 1 s); the warning shown is the
    latest the core computed, and each one is logged with the ego's truth at its time."""

    def __init__(
        self, sc: Scenario, plugin: WarnerPlugin, core: WarnerCore, link: LinkSettings
    ) -> None:
        self._core = core
        self._graded = plugin.graded
        self._observations = _Observations(sc, link)
        self._predict_every = round(PREDICT_PERIOD_S / STEP_S)
        self._warn_every = round(WARN_PERIOD_S / STEP_S)
        self._shown: ReceivedWarning | None = None
        self.log: list[MilWarning] = []
        self.lead_errors_5s_m: list[float] = []
        self._lead_checks: deque[tuple[float, str, float]] = deque()  # (t_s, lead id, x_m)

    def step(self, k: int, truth: Truth) -> None:
        if truth.ego is None:
            return
        core = self._core
        self._observations.push(truth)
        predict, warn = k % self._predict_every == 0, k % self._warn_every == 0
        if predict or warn:
            self._observations.feed(core, truth.t_s)
        self._score_lead_predictions(truth)
        if predict:
            self._lead_check(core.predict(truth.t_s))
        if warn:
            out_w = core.warn(truth.t_s)
            reason = core.diagnostics.reason
            self.log.append(_record(out_w, truth, reason))
            self._shown = ReceivedWarning.from_output(out_w, self._graded, reason)

    def _lead_check(self, prediction: TrafficPrediction | None) -> None:
        """Keep the lead's predicted position 5 s ahead, to score when the time comes."""
        lead_id = self._observations.lead_id
        if prediction is None or prediction.lead_x_m is None or lead_id is None:
            return
        k = round(LEAD_CHECK_AHEAD_S / prediction.dt_s)
        if k < len(prediction.lead_x_m):
            t_s = prediction.t0_s + k * prediction.dt_s
            self._lead_checks.append((t_s, lead_id, float(prediction.lead_x_m[k])))

    def _score_lead_predictions(self, truth: Truth) -> None:
        while self._lead_checks and self._lead_checks[0][0] <= truth.t_s + _EPS:
            _, lead_id, x_m = self._lead_checks.popleft()
            lead = next((v for v in truth.vehicles if v.id == lead_id), None)
            if lead is not None and lead.x_m is not None:  # the lead's x is its rear bumper
                self.lead_errors_5s_m.append(abs(x_m - (lead.x_m - lead.length_m)))

    def shown(self) -> ReceivedWarning | None:
        return self._shown

    def clock_s(self, t_s: float) -> float:
        return t_s

    def finish(self) -> None:
        """The core holds nothing to flush."""


def _loop(
    sc: Scenario,
    plugin: WarnerPlugin,
    drv: Driver,
    core: WarnerCore,
    link: LinkSettings,
    out: Path,
) -> MilRun:
    oracle = Oracle()
    source = _CoreSource(sc, plugin, core, link)
    with SumoWorld(
        sc, out, ego_obeys_signals=drv.obeys_signals, ego_driving=drv.sumo_driving
    ) as world:
        run_loop(world, sc.duration_s, source, drv, oracle)
    return MilRun(
        sc.name,
        plugin.name,
        sc.driver.name,
        oracle.result(),
        tuple(source.log),
        tuple(source.lead_errors_5s_m),
    )


def _record(out: WarningOutput, truth: Truth, reason: str) -> MilWarning:
    ego = truth.ego
    assert ego is not None
    return MilWarning(
        t_s=out.t_s,
        x_m=ego.x_m,
        speed_mps=ego.speed_mps,
        value=out.value,
        color=out.color,
        status=str(out.status),
        reason=reason,
        held_x_m=out.plan_x_m[0] if out.plan_x_m and math.isfinite(out.plan_x_m[0]) else None,
    )


def summary_line(run: MilRun) -> str:
    """One line with the oracle's verdict and the first warning (what the suite compares)."""
    r = run.result

    def num(value: float | None, fmt: str = ".2f") -> str:
        return "-" if value is None else format(value, fmt)

    return (
        f"{run.scenario} {run.warner} driver={run.driver}: "
        f"violation={r.red_light_violation} collision={r.collision} "
        f"stopped={r.stopped_before_bar} stop_gap_m={num(r.stop_gap_m)} "
        f"peak_decel_mps2={num(r.peak_decel_mps2)} min_headway_s={num(r.min_time_headway_s)} "
        f"first_warning_t_s={num(run.first_warning_t_s(), '.1f')}"
    )


def main(argv: Sequence[str] | None = None) -> int:
    """`python -m hil.run.mil SCENARIO [--warner rlrws|baseline] [--driver NAME] [-v]`."""
    parser = OneLineParser(prog="python -m hil.run.mil", description=__doc__.split("\n")[0])
    parser.add_argument("scenario", help="built-in scenario name or TOML file")
    parser.add_argument("--warner", choices=warner_names(), default="rlrws")
    parser.add_argument("--driver", default=None, help="replace the scenario's driver")
    parser.add_argument(
        "--latency-s", type=float, default=None, help="default: the scenario's link's"
    )
    parser.add_argument("-v", "--verbose", action="store_true", help="print every warning")
    args = parser.parse_args(argv)
    try:
        run = run_mil(args.scenario, args.warner, args.driver, args.latency_s)
    except (ScenarioError, ValueError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    if args.verbose:
        for w in run.warnings:
            x = "-" if w.x_m is None else f"{w.x_m:8.1f}"
            print(
                f"t={w.t_s:6.1f} x={x} v={w.speed_mps:5.1f} u={w.value:6.1f} "
                f"{w.color:6} {w.status:13} {w.reason}"
            )
    print(summary_line(run))
    return 0


if __name__ == "__main__":
    sys.exit(main())
