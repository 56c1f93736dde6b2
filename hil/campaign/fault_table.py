"""The fault library's measured outcomes: every kind, at one or two severities, in one window,
on `single-red` and `platoon-green-to-red`, with the `human` driver attentive and blind, run as
a campaign; the table of docs/faults.md.

Each kind is a campaign case (`hil.campaign.model.Case`) whose `faults` list holds that one
fault, from `WINDOW_START_S` for `WINDOW_DURATION_S`: in both scenarios the SPaT has arrived
(12 s), the ego is braking towards the bar, and in platoon-green-to-red the window holds the
yellow (29 s) and the red's onset (34 s). The kind's default parameters, and a second
severity where the size of the fault is the point (`CASES`). A case `clean` (no fault) is the
reference. Realtime-only kinds (`warner-restart`, `cpu-load`) are listed, not run: lockstep
refuses them, and realtime timings on a shared machine would not be the kind's. Every case
runs with the `human` driver at each `--reliance` level (default `attentive` and `blind`), a
campaign factor `driver.params.reliance` as in `paper-faults`; the table gives each case's
rows under each level one below the other.

    python -m hil.campaign.fault_table --out out/fault-table [--workers 2] [--scenario S] [--kind K]
        [--reliance attentive blind] [--table-only]
    python -m hil.campaign.fault_table --campaign-file hil/campaign/builtin/paper-faults.toml

The first runs the campaign into DIR (results.parquet, report.html, run folders) and writes
DIR/fault-table.md; the second writes the built-in `paper-faults` campaign from `CASES`.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import tomli_w

from hil.faults import ALL_KINDS
from rlrws.common.input_errors import OneLineParser
from rlrws.messages.faults import RIG, FaultSpec

WINDOW_START_S = 15.0
WINDOW_DURATION_S = 20.0
SCENARIOS = ("single-red", "platoon-green-to-red")
PAPER_SCENARIOS = (
    "single-red",
    "single-green-to-red",
    "single-ignore",
    "platoon-red",
    "platoon-green-to-red",
    "platoon-queue",
)
PAPER_SEEDS = (1, 2, 3)
PAPER_RELIANCE = ("attentive", "blind")
"""paper-faults' drivers: the `human` who looks at the light when the display has no advice
(attentive) and the one who never does (blind, `compliant`'s behaviour: the worst case)."""
CLEAN = "clean"
TOP_OF_HOUR_UTC_T0 = "2026-06-15T14:59:35Z"
"""timemark-rollover's case: the hour turns at t = 25 s, inside the window."""


@dataclass(frozen=True)
class FaultCase:
    """One kind at one severity; `scenario` sets other scenario fields it needs."""

    kind: str
    params: Mapping[str, Any] = field(default_factory=dict)
    scenario: Mapping[str, Any] = field(default_factory=dict)

    @property
    def name(self) -> str:
        settings = ", ".join(f"{k}={v}" for k, v in self.params.items())
        return f"{self.kind} ({settings})" if settings else self.kind

    def fault_table(self) -> dict[str, Any]:
        return {
            "kind": self.kind,
            "start_s": WINDOW_START_S,
            "duration_s": WINDOW_DURATION_S,
            "params": dict(self.params),
        }

    def case(self) -> dict[str, Any]:
        """The campaign file's `[[cases]]` table."""
        return {"name": self.name, "set": {**self.scenario, "faults": [self.fault_table()]}}


SECOND_SEVERITY: dict[str, tuple[Mapping[str, Any], ...]] = {
    "spat-end-time-offset": ({"offset_s": -5.0},),
    "spat-end-unknown": ({"during": "always"},),
    "rsu-clock-offset": ({"offset_s": 0.3},),
    "link-latency": ({"extra_s": 2.0},),
    "gnss-clock-offset": ({"offset_s": 0.5},),
    "can-speed-bias": ({"bias_mps": 4.0},),
}
"""The kinds where the size of the fault decides whether it is seen: a second severity
(`spat-end-unknown`'s is its reach: every phase's end unknown, not only a red's)."""
OWN_SEVERITIES: dict[str, tuple[Mapping[str, Any], ...]] = {
    "gnss-bias": ({"along_m": 3.0}, {"along_m": 10.0}),
}
"""Kinds whose default is no fault at all (gnss-bias: 0 m), at two severities instead."""
SCENARIO_SETTINGS: dict[str, Mapping[str, Any]] = {
    "timemark-rollover": {"utc_t0": TOP_OF_HOUR_UTC_T0},
}


def realtime_only(kind: str) -> bool:
    """A rig kind that lockstep refuses (`hil.run.fault_control.build_rig_faults`)."""
    if RIG not in ALL_KINDS[kind].locations:
        return False
    spec = FaultSpec(kind=kind, start_s=WINDOW_START_S, duration_s=WINDOW_DURATION_S)
    return bool(ALL_KINDS.build(spec).realtime_only)


def fault_cases(kinds: Sequence[str] | None = None) -> list[FaultCase]:
    """Every lockstep kind (or the ones given) at its severities, in the registry's order."""
    out = []
    for kind in ALL_KINDS.names() if kinds is None else kinds:
        if kind not in ALL_KINDS:
            raise ValueError(f"unknown fault kind {kind!r}")
        if realtime_only(kind):
            continue
        settings = SCENARIO_SETTINGS.get(kind, {})
        severities = OWN_SEVERITIES.get(kind) or ({}, *SECOND_SEVERITY.get(kind, ()))
        out += [FaultCase(kind, params, settings) for params in severities]
    return out


def campaign_data(
    name: str,
    description: str,
    scenarios: Sequence[str],
    cases: Sequence[FaultCase],
    seeds: Sequence[int] | None = None,
    reliance: Sequence[str] | None = None,
) -> dict[str, Any]:
    """A campaign file: the scenarios × a clean case and `cases` (× `seeds`, if given; × the
    `human` driver's `reliance` levels, if given, instead of each scenario's own driver)."""
    data: dict[str, Any] = {
        "name": name,
        "description": description,
        "scenarios": list(scenarios),
        "warners": ["rlrws"],
        "design": "grid",
        "keep_recording": False,
        "keep_figures": False,
        "cases": [{"name": CLEAN, "set": {}}, *(c.case() for c in cases)],
    }
    factors: dict[str, list[Any]] = {}
    if seeds:
        factors["seed"] = list(seeds)
    if reliance:
        data["drivers"] = ["human"]
        factors["driver.params.reliance"] = list(reliance)
    if factors:
        data["factors"] = factors
    return data


def paper_faults_text() -> str:
    """The built-in `paper-faults` campaign file."""
    header = (
        "# Generated by `python -m hil.campaign.fault_table --campaign-file\n"
        "# hil/campaign/builtin/paper-faults.toml` from the cases of hil/campaign/fault_table.py:\n"
        "# edit them there.\n"
        f"# Every fault from t = {WINDOW_START_S:g} s for {WINDOW_DURATION_S:g} s.\n"
    )
    data = campaign_data(
        "paper-faults",
        "the paper's six simulations x the fault library (lockstep kinds, one or two "
        "severities) x three seeds x a driver who looks at the light (attentive) and one who "
        "does not (blind)",
        PAPER_SCENARIOS,
        fault_cases(),
        PAPER_SEEDS,
        PAPER_RELIANCE,
    )
    return header + tomli_w.dumps(data)


# --- the table -------------------------------------------------------------------------------

RELIANCE_FACTOR = "driver.params.reliance"
VERDICTS = ("worse", "same", "better")
COLUMNS = (
    "fault (params)",
    "driver",
    "detected",
    "degraded after s",
    "recovered after s",
    "violation",
    "collision",
    "vs unaided",
    "false green s",
    "accel advice s",
    "peak decel m/s²",
    "note",
)


def _number(value: Any) -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "-"
    return f"{round(value, 2):g}" if isinstance(value, int | float) else str(value)


def _json(value: Any) -> Any:
    return json.loads(value) if isinstance(value, str) else value


def driver_of(row: Mapping[str, Any]) -> str:
    """The row's driver: the `human`'s reliance level, or the driver's name."""
    return str(row.get(RELIANCE_FACTOR) or row.get("driver") or "-")


def table_row(row: Mapping[str, Any]) -> list[str]:
    """One store row (a run's metrics flattened) as a table row."""
    name = str(row.get("case"))
    driver = driver_of(row)
    if row.get("status") == "error":
        return [name, driver, *(["-"] * (len(COLUMNS) - 3)), f"error: {row.get('error')}"]
    faults = _json(row.get("faults")) or [{}]
    f = faults[-1]
    note = []
    if f.get("degraded_at_start"):
        note.append("degraded when it started")
    for rig in _json(row.get("rig_faults")) or []:
        if rig.get("blind_s") is not None:
            note.append(f"blind {_number(rig['blind_s'])} s")
    if row.get("vs_unaided.verdict") == "worse":
        note.append(f"worse than unaided: {row.get('vs_unaided.reason')}")
    detected = "-" if name == CLEAN else ("yes" if f.get("detected") else "no")
    return [
        name,
        driver,
        detected,
        _number(f.get("time_to_degraded_s")),
        _number(f.get("recovered_after_s")),
        "yes" if row.get("red_light_violation") else "no",
        "yes" if row.get("collision") else "no",
        _number(row.get("vs_unaided.verdict")),
        _number(f.get("false_green_s", row.get("warning_quality.false_green_s"))),
        _number(
            f.get(
                "accel_advice_when_stop_needed_s",
                row.get("warning_quality.accel_advice_when_stop_needed_s"),
            )
        ),
        _number(row.get("peak_decel_mps2")),
        "; ".join(note),
    ]


def verdict_counts(
    rows: Sequence[Mapping[str, Any]], scenarios: Sequence[str], drivers: Sequence[str]
) -> list[str]:
    """The `vs unaided` verdicts counted per scenario and driver (the clean run and errors not
    counted), as a markdown table."""
    head = ["scenario", "driver", *VERDICTS, "none"]
    lines = ["| " + " | ".join(head) + " |", "|" + " --- |" * len(head)]
    for scenario in scenarios:
        for driver in drivers:
            mine = [
                r
                for r in rows
                if r.get("scenario") == scenario
                and driver_of(r) == driver
                and r.get("case") != CLEAN
                and r.get("status") != "error"
            ]
            counts = [sum(r.get("vs_unaided.verdict") == v for r in mine) for v in VERDICTS]
            cells = [scenario, driver, *map(str, counts), str(len(mine) - sum(counts))]
            lines.append("| " + " | ".join(cells) + " |")
    return lines


def write_table(rows: Sequence[Mapping[str, Any]], scenarios: Sequence[str]) -> str:
    """The markdown tables, one per scenario, the clean runs first, then the cases in order,
    each case's drivers one below the other (in the reliance order of `PAPER_RELIANCE`, then
    any other by name); the verdicts counted; the realtime-only kinds named below."""
    order = {c.name: k for k, c in enumerate(fault_cases(), start=1)}
    drivers = sorted(
        {driver_of(r) for r in rows if r.get("scenario") in scenarios},
        key=lambda d: (PAPER_RELIANCE.index(d) if d in PAPER_RELIANCE else len(PAPER_RELIANCE), d),
    )

    def key(r: Mapping[str, Any]) -> tuple[int, int]:
        case = 0 if r.get("case") == CLEAN else order.get(str(r["case"]), 999)
        return case, drivers.index(driver_of(r))

    lines = []
    for scenario in scenarios:
        mine = sorted((r for r in rows if r.get("scenario") == scenario), key=key)
        lines += [f"**{scenario}**", "", "| " + " | ".join(COLUMNS) + " |"]
        lines.append("|" + " --- |" * len(COLUMNS))
        lines += ["| " + " | ".join(table_row(r)) + " |" for r in mine]
        lines.append("")
    lines += ["**vs unaided, the faulty runs counted**", ""]
    lines += [*verdict_counts(rows, scenarios, drivers), ""]
    rt = [k for k in ALL_KINDS.names() if realtime_only(k)]
    lines.append(f"Realtime only, not in the table: {', '.join(f'`{k}`' for k in rt)}.")
    return "\n".join(lines) + "\n"


def main(argv: Sequence[str] | None = None) -> int:
    ap = OneLineParser(
        prog="python -m hil.campaign.fault_table", description=__doc__.split("\n")[0]
    )
    ap.add_argument("--out", type=Path, help="the campaign folder; writes fault-table.md there")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--scenario", action="append", help="default: " + ", ".join(SCENARIOS))
    ap.add_argument("--kind", action="append", help="default: every lockstep kind")
    ap.add_argument(
        "--reliance",
        nargs="+",
        choices=PAPER_RELIANCE + ("complacent",),
        default=list(PAPER_RELIANCE),
        help="the human driver's reliance levels (default: attentive blind)",
    )
    ap.add_argument("--campaign-file", type=Path, help="write the paper-faults campaign file")
    ap.add_argument(
        "--table-only", action="store_true", help="no runs: the table from DIR/results.parquet"
    )
    args = ap.parse_args(argv)
    if args.campaign_file:
        args.campaign_file.write_text(paper_faults_text(), encoding="utf-8")
        return 0
    if args.out is None:
        ap.error("give --out DIR (or --campaign-file FILE)")
    scenarios = args.scenario or list(SCENARIOS)
    if args.table_only:
        import pyarrow.parquet as pq

        from hil.campaign.store import RESULTS_FILE

        text = write_table(pq.read_table(args.out / RESULTS_FILE).to_pylist(), scenarios)
        (args.out / "fault-table.md").write_text(text, encoding="utf-8")
        print(text)
        return 0
    from hil.campaign.campaign import run_campaign

    data = campaign_data(
        "fault-outcomes",
        "every fault kind on single-red and platoon-green-to-red, the human driver at each "
        "reliance level",
        scenarios,
        fault_cases(args.kind),
        reliance=args.reliance,
    )
    args.out.mkdir(parents=True, exist_ok=True)
    path = args.out / "fault-outcomes.toml"
    path.write_text(tomli_w.dumps(data), encoding="utf-8")
    result = run_campaign(path, args.out, workers=args.workers)
    text = write_table(result.rows, scenarios)
    (args.out / "fault-table.md").write_text(text, encoding="utf-8")
    print(text)
    return 1 if result.errors or result.interrupted else 0


if __name__ == "__main__":
    raise SystemExit(main())
