"""One scenario at several connected-vehicle penetrations: what the warner saw and did.

Every flow of the scenario gets the same `connected_share`; the same vehicles depart at the
same times at every share (`hil.scenarios.flows` draws departures apart from the share), so
what changes is the data the warner gets, and what follows from it. Each share runs in
lockstep into `OUT/share-<s>/`; the table says, per share: the connected vehicles of the run
and those whose BSMs reached the warner, the most connected vehicles on the ego's lane the
warner used at once (its `connected_on_lane`), the ego's outcome (violation, stop and its gap
to the bar, peak deceleration, least time headway), the warning (first yellow-or-red, largest
value) and how far the ego ended up from where the warner's plan put it 5 s ahead
(`plan_error_5s_m`, mean and max over the warnings with a plan), and what the warner believed
against SUMO's truth, from the run's `prediction_quality` (`hil.judge.prediction_quality`: the
predictions it published beside its warnings): the lead prediction error's median at 1, 2, 5
and 10 s and 95th percentile at 5 and 10 s (`lead_err_m_p50_5s`, ...; `lead_scored`: the
predictions scored at 5 s), the filter's NEES per degree of freedom on the speeds and on the
densities of the cells before the bar, and its NIS per degree of freedom (1 for a consistent
filter). The model in the loop (`hil.run.mil`, the same scenario and share, the core
in-process on the truth) scores its prediction too: `mil_lead_error_5s_m`, how far the lead was
from where the prediction put it 5 s ahead (mean, max).

    python -m hil.run.penetration flow-red --shares 0 0.5 1 [--seed N] --out out/penetration
"""

from __future__ import annotations

import bisect
import json
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from mcap.reader import make_reader

from hil.run.mil import MilRun, run_mil
from hil.run.rig import run_scenario
from hil.scenarios import ScenarioError, load_scenario
from hil.scenarios.flows import flow_vehicles
from hil.scenarios.model import Scenario, check_seed
from hil.sim.trajectory import read_trajectory
from rlrws.bus.mcap_format import raw_payload
from rlrws.common.input_errors import OneLineParser
from rlrws.j2735 import Bsm, decode_frame

PLAN_AHEAD_S = 5.0
WARNINGS_TOPIC = "/raw/rlrws-warner/warner/warning"
BSMS_TOPIC = "/raw/obu-sim/obu/v2x"
COLUMNS = (
    "share",
    "connected",
    "heard",
    "used_max",
    "red_light_violation",
    "stopped_before_bar",
    "stop_gap_m",
    "peak_decel_mps2",
    "min_time_headway_s",
    "first_warning_t_s",
    "warning_max",
    "plan_error_5s_m_mean",
    "plan_error_5s_m_max",
    "mil_lead_error_5s_m_mean",
    "mil_lead_error_5s_m_max",
    "lead_scored",
    "lead_err_m_p50_1s",
    "lead_err_m_p50_2s",
    "lead_err_m_p50_5s",
    "lead_err_m_p50_10s",
    "lead_err_m_p95_5s",
    "lead_err_m_p95_10s",
    "nees_speed_per_dof",
    "nees_density_per_dof",
    "nis_per_dof",
)


def at_share(scenario: Scenario, share: float) -> Scenario:
    """`scenario` with every flow's connected_share set to `share`, validated."""
    data = scenario.model_dump()
    data["flows"] = [{**flow, "connected_share": share} for flow in data["flows"]]
    return Scenario.model_validate(data)


def _recording(run_dir: Path) -> tuple[list[dict[str, Any]], set[bytes]]:
    """The warner's warnings and the TemporaryIDs of the connected BSMs it was handed."""
    warnings: list[dict[str, Any]] = []
    heard: set[bytes] = set()
    with (run_dir / "recording.mcap").open("rb") as stream:
        for _, channel, msg in make_reader(stream).iter_messages(
            topics=[WARNINGS_TOPIC, BSMS_TOPIC]
        ):
            payload = raw_payload(msg.data)  # raw channels: the run's views may not be there
            if channel.topic == WARNINGS_TOPIC:
                warnings.append(json.loads(payload))
            elif isinstance(frame := decode_frame(payload), Bsm):
                heard.add(frame.core.temp_id)
    return warnings, heard


def plan_errors_m(run_dir: Path, warnings: Sequence[dict[str, Any]]) -> list[float]:
    """|x the plan gave for t + 5 s - x the ego had then|, per warning with such a point."""
    rows = read_trajectory(run_dir / "trajectory.csv")
    times = [r.t_s for r in rows]
    out = []
    for w in warnings:
        target = w["t_s"] + PLAN_AHEAD_S
        plan = dict(zip(w["plan_t_s"], w["plan_x_m"], strict=True))
        planned = next(
            (x for t, x in plan.items() if t is not None and abs(t - target) < 1e-6), None
        )
        k = bisect.bisect_left(times, target - 1e-6)
        if planned is None or k == len(rows) or abs(times[k] - target) > 1e-6:
            continue
        out.append(abs(planned - rows[k].x_m))
    return out


def _mean_max(values: Sequence[float]) -> tuple[float | None, float | None]:
    if not values:
        return None, None
    return round(sum(values) / len(values), 2), round(max(values), 2)


def believed(metrics: dict[str, Any]) -> dict[str, Any]:
    """The table's columns of what the warner believed (its run's `prediction_quality`; None
    for a warner that published no prediction)."""
    quality = metrics.get("prediction_quality") or {}
    lead = quality.get("lead_error", {})
    nees = quality.get("nees", {})

    def err(h: str, key: str) -> Any:
        return lead.get(h, {}).get(key)

    return {
        "lead_scored": err("h5s", "n"),
        **{f"lead_err_m_p50_{h}s": err(f"h{h}s", "x_m_p50") for h in (1, 2, 5, 10)},
        **{f"lead_err_m_p95_{h}s": err(f"h{h}s", "x_m_p95") for h in (5, 10)},
        "nees_speed_per_dof": nees.get("speed", {}).get("per_dof_mean"),
        "nees_density_per_dof": nees.get("density", {}).get("per_dof_mean"),
        "nis_per_dof": quality.get("nis", {}).get("per_dof_mean"),
    }


def summarise(
    scenario: Scenario, share: float, run_dir: Path, mil: MilRun | None = None
) -> dict[str, Any]:
    """One row of the table from a finished run's folder (and its MIL twin's run)."""
    metrics = json.loads((run_dir / "metrics.json").read_text())
    warnings, heard = _recording(run_dir)
    vehicles = flow_vehicles(scenario.flows, scenario.seed, scenario.duration_s)
    plan_mean, plan_max = _mean_max(plan_errors_m(run_dir, warnings))
    lead_mean, lead_max = _mean_max(mil.lead_errors_5s_m if mil else ())
    used = [w["diagnostics"].get("connected_on_lane") or 0 for w in warnings]
    return {
        "share": share,
        "connected": sum(v.connected for v in vehicles),
        "heard": len(heard),
        "used_max": max(used, default=0),
        **{key: metrics[key] for key in COLUMNS if key in metrics},
        "plan_error_5s_m_mean": plan_mean,
        "plan_error_5s_m_max": plan_max,
        "mil_lead_error_5s_m_mean": lead_mean,
        "mil_lead_error_5s_m_max": lead_max,
        **believed(metrics),
    }


def markdown(rows: Sequence[dict[str, Any]]) -> str:
    lines = ["| " + " | ".join(COLUMNS) + " |", "|" + " --- |" * len(COLUMNS)]
    lines += ["| " + " | ".join(str(row[c]) for c in COLUMNS) + " |" for row in rows]
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    parser = OneLineParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("scenario", help="a built-in scenario with flows, or a .toml file")
    parser.add_argument("--shares", type=float, nargs="+", default=[0.0, 0.5, 1.0])
    parser.add_argument("--seed", type=int, help="default: the scenario's seed")
    parser.add_argument("--out", type=Path, default=Path("out/penetration"))
    args = parser.parse_args(argv)
    try:
        base = load_scenario(args.scenario)
        if args.seed is not None:
            base = base.model_copy(update={"seed": check_seed(args.seed)})
        scenarios = [(share, at_share(base, share)) for share in args.shares]
    except (ScenarioError, ValueError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    if not base.flows:
        print(f"error: scenario {base.name!r} has no [[flows]]", file=sys.stderr)
        return 2
    rows = []
    for share, scenario in scenarios:
        run_dir = args.out / f"share-{share:g}"
        res = run_scenario(
            scenario, warner=scenario.warner, driver=None, mode="lockstep", seed=None,
            out_dir=run_dir,
        )  # fmt: skip
        if not res.ok:
            print(f"error: share {share:g}: {res.error}", file=sys.stderr)
            return 1
        mil = run_mil(scenario, scenario.warner, out_dir=args.out / f"mil-share-{share:g}")
        rows.append(summarise(scenario, share, run_dir, mil))
    (args.out / "penetration.json").write_text(json.dumps(rows, indent=2) + "\n")
    print(markdown(rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
