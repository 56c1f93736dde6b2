"""The campaign's report: report.md and report.html (`templates/campaign_report.html`, the
reports' one stylesheet) from results.parquet. A campaign stopped before its end says so
first, with the command line that runs the rest (`--resume`).

The envelope is drawn as heatmaps of four rates over two factors (the campaign's
`report_axes`, else the first two that vary): red-light violations, missed warnings, runs
with acceleration advice while a stop was needed and runs worse than their unaided run
(`vs_unaided.worse`, docs/oracle.md), each the share of the cell's finished runs.
Below them, bars: per fault kind when the campaign varies one (a factor `faults[i].kind`),
otherwise per value of each factor. Then the verdicts against the unaided runs and the table
of the runs worse than theirs (`worse_than_unaided`, the filter), the break-point table of
the search, the worst runs (those that errored, failed or did worse than unaided, at most
ten: errors first, then most failed checks, then hardest braking) with their figure and the
command that re-runs each, and the throughput. Factors and measures carry their units
(`hil.scenarios.metric_names.metric_label`).
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from matplotlib import colormaps
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from hil.judge.metrics import RunInfo
from hil.scenarios.metric_names import metric_label
from hil.sim.trajectory import TrajectoryFormatError
from hil.writeup.pages import render
from hil.writeup.run_folder import RUN_FIGURE
from hil.writeup.run_report import draw_run_figure

RATES: tuple[tuple[str, str], ...] = (
    ("red-light violation", "red_light_violation"),
    ("missed warning", "warning_quality.missed"),
    (
        "acceleration advice when a stop is needed",
        "warning_quality.accel_advice_when_stop_needed_s",
    ),
    ("worse than unaided", "vs_unaided.worse"),
)
MAX_LEVELS = 8
"""A factor with more distinct values (a random or LHS design) is binned into BINS bins."""
BINS = 6
WORST = 10
"""The most runs the report shows as worst (those that errored, failed or did worse than
their unaided run, worst first)."""
VERDICTS = ("better", "same", "worse")
HEATMAP_CMAP = "Reds"
DARK_CELL = 0.5
"""A heatmap cell darker than this (relative luminance, 0..1) gets a white label, else black."""
THROUGHPUT_LABELS = {
    "points": "runs stored",
    "ran now": "runs run now",
    "finished before (resumed)": "finished before (resumed)",
    "workers": "workers",
    "wall_s": "wall time (s)",
    "runs_per_hour": "runs per hour",
    "mean_run_wall_s": "mean wall time of a run (s)",
    "startup_s": "start-up, cluster and first run less its own time (s)",
    "steady_runs_per_hour": "steady runs per hour, after the first",
}
"""The throughput's keys (`hil.campaign.campaign._throughput`) as a reader's names."""


@dataclass(frozen=True)
class Interrupted:
    """A campaign stopped before its end (Ctrl-C): the report says so and how to go on."""

    planned: int
    """The points the campaign planned (its design; a search adds its own)."""
    resume: str
    """The command line that runs the rest (`--resume`)."""


@dataclass(frozen=True)
class WorstRun:
    """One of the worst runs as the report shows it."""

    point_id: str
    who: str
    settings: str
    status: str
    why: str
    figure: Path | None
    repro: str


def _run_figure(row: Mapping[str, Any]) -> Path | None:
    """The run's figure.png, drawn from its trajectory now if the run drew none (a campaign
    without `keep_figures`); None for a run that left no trajectory (an error)."""
    run_dir = Path(str(row.get("run_dir")))
    figure = run_dir / RUN_FIGURE
    if figure.exists():
        return figure
    info = RunInfo(
        str(row.get("scenario")),
        str(row.get("warner")),
        str(row.get("driver")),
        row.get("mode") or "lockstep",
        row.get("seed"),
    )
    try:
        return draw_run_figure(run_dir, info)
    except TrajectoryFormatError:
        return None


def _hit(row: Mapping[str, Any], metric: str) -> bool:
    value = row.get(metric)
    return bool(value) if isinstance(value, bool) else isinstance(value, int | float) and value > 0


def _levels(rows: Sequence[Mapping[str, Any]], factor: str) -> tuple[list[str], list[str]]:
    """Each row's level label of `factor` and the labels in order."""
    values = [r.get(factor) for r in rows]
    distinct = sorted({v for v in values if v is not None}, key=lambda v: (str(type(v)), v))
    numeric = all(isinstance(v, int | float) and not isinstance(v, bool) for v in distinct)
    if len(distinct) <= MAX_LEVELS or not numeric:
        return [str(v) for v in values], [str(v) for v in distinct]
    lo, hi = float(distinct[0]), float(distinct[-1])
    width = (hi - lo) / BINS
    edges = [lo + k * width for k in range(BINS + 1)]
    names = [f"{edges[k]:.3g}–{edges[k + 1]:.3g}" for k in range(BINS)]
    return [
        names[min(int((float(v) - lo) / width), BINS - 1)] if v is not None else "None"
        for v in values
    ], names


def _rate(rows: Sequence[Mapping[str, Any]], metric: str) -> float:
    done = [r for r in rows if r.get("status") in ("passed", "failed")]
    return sum(_hit(r, metric) for r in done) / len(done) if done else float("nan")


def varying_factors(rows: Sequence[Mapping[str, Any]], factors: Sequence[str]) -> list[str]:
    return [f for f in factors if len({str(r.get(f)) for r in rows}) > 1]


def label_color(share: float) -> str:
    """The colour of a heatmap cell's label, readable on the cell: white on a dark cell, black
    on a light one or on an empty cell (nan: no finished run, drawn blank)."""
    if share != share:
        return "black"
    r, g, b, _ = colormaps[HEATMAP_CMAP](share)
    return "white" if 0.2126 * r + 0.7152 * g + 0.0722 * b < DARK_CELL else "black"


def draw_heatmaps(rows: Sequence[Mapping[str, Any]], x: str, y: str, path: Path) -> Path:
    """The rates over factors x and y (`heatmaps`) as `path` (PNG)."""
    heatmaps(rows, x, y).savefig(path, dpi=90)
    return path


def heatmaps(rows: Sequence[Mapping[str, Any]], x: str, y: str) -> Figure:
    """The rates over factors x and y, one panel each, each cell labelled with its share in
    a colour readable on it (`label_color`)."""
    xs, x_names = _levels(rows, x)
    ys, y_names = _levels(rows, y)
    columns = 2  # two by two: each panel wide enough to read at a page's width
    rows_of_panels = -(-len(RATES) // columns)
    fig = Figure(figsize=(5.5 * columns, 4.2 * rows_of_panels), layout="constrained")
    FigureCanvasAgg(fig)
    for k, (title, metric) in enumerate(RATES):
        ax = fig.add_subplot(rows_of_panels, columns, k + 1)
        grid = [
            [
                _rate(
                    [r for r, a, b in zip(rows, xs, ys, strict=True) if a == xn and b == yn], metric
                )
                for xn in x_names
            ]
            for yn in y_names
        ]
        image = ax.imshow(grid, vmin=0, vmax=1, cmap=HEATMAP_CMAP, origin="lower", aspect="auto")
        ax.set_xticks(range(len(x_names)), x_names, rotation=45, ha="right")
        ax.set_yticks(range(len(y_names)), y_names)
        ax.set_xlabel(metric_label(x))
        ax.set_ylabel(metric_label(y))
        ax.set_title(title, fontsize=10)
        for i, line in enumerate(grid):
            for j, value in enumerate(line):
                ax.text(
                    j,
                    i,
                    "–" if value != value else f"{value:.0%}",
                    ha="center",
                    va="center",
                    fontsize=11,
                    color=label_color(value),
                )
        fig.colorbar(image, ax=ax, label="share of runs")
    return fig


def draw_bars(rows: Sequence[Mapping[str, Any]], factor: str, path: Path) -> Path:
    """The rates per level of `factor` (`bars`) as `path` (PNG)."""
    bars(rows, factor).savefig(path, dpi=90)
    return path


def bars(rows: Sequence[Mapping[str, Any]], factor: str) -> Figure:
    """The rates and the share of failed runs per level of `factor`, the legend beside the
    axes."""
    levels, names = _levels(rows, factor)
    series = [*RATES, ("failed acceptance", "")]
    # the legend beside the axes takes about 3 in of the width
    fig = Figure(figsize=(max(5.0, 1.2 * len(names) + 2) + 3.0, 3.5), layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(1, 1, 1)
    width = 0.8 / len(series)
    for k, (title, metric) in enumerate(series):
        values = []
        for name in names:
            cell = [r for r, level in zip(rows, levels, strict=True) if level == name]
            if metric:
                values.append(_rate(cell, metric))
            else:
                done = [r for r in cell if r.get("status") != "error"]
                values.append(
                    sum(r.get("status") == "failed" for r in done) / len(done) if done else 0.0
                )
        ax.bar([i + k * width for i in range(len(names))], values, width, label=title)
    ax.set_xticks([i + 0.4 - width / 2 for i in range(len(names))], names)
    ax.set_xlabel(metric_label(factor))
    ax.set_ylabel("share of runs")
    ax.set_ylim(0, 1)
    # beside the axes, not over the bars (the layout makes room for it)
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0.0)
    return fig


def failed_checks(row: Mapping[str, Any]) -> list[str]:
    checks = json.loads(str(row.get("acceptance.checks") or "[]"))
    return [c["name"] for c in checks if not c["passed"]]


def worse_than_unaided(rows: Sequence[Mapping[str, Any]]) -> list[Mapping[str, Any]]:
    """The runs whose verdict against their unaided run is `worse`."""
    return [r for r in rows if r.get("vs_unaided.verdict") == "worse"]


def _vs_unaided_section(
    rows: Sequence[Mapping[str, Any]], factors: Sequence[str]
) -> list[tuple[str, Any]]:
    """The verdicts' counts and the table of the runs worse than their unaided run."""
    done = [r for r in rows if r.get("status") in ("passed", "failed")]
    counts = {v: sum(r.get("vs_unaided.verdict") == v for r in done) for v in VERDICTS}
    unpaired = len(done) - sum(counts.values())
    text = ", ".join(f"{n} {v}" for v, n in counts.items()) + f", {unpaired} without a pair"
    own = ("scenario", "warner", "driver", "seed")
    factors = [f for f in factors if f not in own]  # a factor `seed` has its column
    headers = ("run", *own, *map(metric_label, factors), "worse than unaided")
    cells = [
        [
            r.get("point_id"),
            r.get("scenario"),
            r.get("warner"),
            r.get("driver"),
            r.get("seed"),
            *(r.get(f) for f in factors),
            r.get("vs_unaided.reason"),
        ]
        for r in worse_than_unaided(done)
    ]
    items: list[tuple[str, Any]] = [("text", f"Finished runs against their unaided run: {text}.")]
    if cells:
        items.append(("table", (headers, cells)))
    return items


def worst_runs(rows: Sequence[Mapping[str, Any]], count: int = WORST) -> list[Mapping[str, Any]]:
    rank = {"error": 0, "failed": 1, "passed": 2}

    def key(r: Mapping[str, Any]) -> tuple[int, int, float]:
        decel = r.get("peak_decel_mps2")
        return (
            rank.get(str(r.get("status")), 0),
            -len(failed_checks(r)),
            -(decel if isinstance(decel, int | float) else 0.0),
        )

    return sorted(rows, key=key)[:count]


def worst_few(rows: Sequence[Mapping[str, Any]], count: int = WORST) -> list[Mapping[str, Any]]:
    """The worst runs the report shows: those that errored, failed or did worse than their
    unaided run, worst first (`worst_runs`), at most `count`; none when every run passed."""
    bad = [r for r in rows if r.get("status") != "passed" or r.get("vs_unaided.verdict") == "worse"]
    return worst_runs(bad, count)


def _md_table(headers: Sequence[str], rows: Sequence[Sequence[Any]]) -> list[str]:
    def line(cells: Sequence[Any]) -> str:
        return "| " + " | ".join(str(c).replace("|", "\\|") for c in cells) + " |"

    return [line(headers), line(["---"] * len(headers)), *(line(r) for r in rows)]


def write_report(
    out_dir: Path,
    rows: Sequence[Mapping[str, Any]],
    factors: Sequence[str],
    breaks: Sequence[Mapping[str, Any]],
    throughput: Mapping[str, Any],
    name: str,
    axes: Sequence[str] = (),
    interrupted: Interrupted | None = None,
) -> tuple[Path, Path]:
    """Write report.md, report.html and their figures into `out_dir`; `interrupted`: the
    campaign stopped before its end, which both say first, with how to run the rest."""
    fig_dir = out_dir / "report-figures"
    fig_dir.mkdir(parents=True, exist_ok=True)
    design = [r for r in rows if r.get("phase") == "design"] or list(rows)
    varying = varying_factors(design, factors)
    axes = list(axes) or varying[:2]
    sections: list[tuple[str, list[tuple[str, Any]]]] = []
    envelope: list[tuple[str, Any]] = []
    if len(axes) == 2:
        path = draw_heatmaps(design, axes[0], axes[1], fig_dir / "envelope.png")
        labels = " and ".join(map(metric_label, axes))
        envelope.append(("image", (path, f"rates over {labels}")))
    else:
        envelope.append(("text", "No heatmap: fewer than two factors vary."))
    fault_kinds = [f for f in factors if f.startswith("faults") and f.endswith(".kind")]
    for factor in fault_kinds or varying:
        path = draw_bars(design, factor, fig_dir / f"bars-{_slug(factor)}.png")
        envelope.append(("image", (path, f"rates per {metric_label(factor)}")))
    sections.append(("Envelope", envelope))
    sections.append(("Against the unaided runs", _vs_unaided_section(rows, factors)))
    if breaks:
        headers = (
            "group",
            "factor",
            "check",
            "last pass",
            "last pass run",
            "first fail",
            "first fail run",
            "note",
        )
        cells = [
            [
                metric_label(str(b.get(k))) if k == "factor" else b.get(k)
                for k in (
                    "group",
                    "factor",
                    "check",
                    "last_pass",
                    "last_pass_run",
                    "first_fail",
                    "first_fail_run",
                    "note",
                )
            ]
            for b in breaks
        ]
        sections.append(("Break points", [("table", (headers, cells))]))
    worst: list[tuple[str, Any]] = [("run", w) for w in _worst(rows, factors)]
    if not worst:
        worst.append(("text", "None: every run passed, and none did worse than its unaided run."))
    sections.append(("Worst runs", worst))
    sections.append(
        (
            "Throughput",
            [
                (
                    "table",
                    (
                        ("measure", "value"),
                        [[THROUGHPUT_LABELS.get(k, k), v] for k, v in throughput.items()],
                    ),
                )
            ],
        )
    )
    counts = {s: sum(r.get("status") == s for r in rows) for s in ("passed", "failed", "error")}
    summary = f"{len(rows)} runs: " + ", ".join(f"{n} {s}" for s, n in counts.items())
    md_path, html_path = out_dir / "report.md", out_dir / "report.html"
    md_path.write_text(
        _markdown(name, summary, sections, out_dir, interrupted, len(rows)), encoding="utf-8"
    )
    page = render(
        "campaign_report.html",
        name=name,
        summary=summary,
        counts=counts,
        interrupted=interrupted,
        notice=interrupted_text(interrupted, len(rows)) if interrupted else None,
        sections=[(title, _html_items(items, out_dir)) for title, items in sections],
    )
    html_path.write_text(page, encoding="utf-8")
    return md_path, html_path


def _worst(rows: Sequence[Mapping[str, Any]], factors: Sequence[str]) -> list[WorstRun]:
    out = []
    for r in worst_few(rows):
        why = r.get("error") or ", ".join(failed_checks(r)) or "passed"
        if r.get("vs_unaided.verdict") == "worse":
            why += f"; worse than unaided: {r.get('vs_unaided.reason')}"
        settings = ", ".join(f"{metric_label(f)} = {r.get(f)}" for f in factors) or "-"
        who = f"{r.get('scenario')} / {r.get('warner')} / {r.get('driver')}, seed {r.get('seed')}"
        status = str(r.get("status"))
        out.append(
            WorstRun(
                str(r["point_id"]), who, settings, status, why, _run_figure(r), str(r.get("repro"))
            )
        )
    return out


def _html_items(items: Sequence[tuple[str, Any]], base: Path) -> list[tuple[str, Any]]:
    """A section's items for the template: images by their path from the report."""
    out: list[tuple[str, Any]] = []
    for kind, body in items:
        if kind == "image":
            out.append((kind, (_rel(body[0], base), body[1])))
        elif kind == "run":
            figure = _rel(body.figure, base) if body.figure is not None else None
            out.append((kind, (body, figure)))
        else:
            out.append((kind, body))
    return out


def _slug(text: str) -> str:
    return "".join(c if c.isalnum() else "-" for c in text)


def _rel(path: Path, base: Path) -> str:
    try:
        return path.resolve().relative_to(base.resolve()).as_posix()
    except ValueError:
        return path.resolve().as_posix()


def interrupted_text(interrupted: Interrupted, stored: int) -> str:
    """What the report says first of a campaign that stopped before its end."""
    return (
        f"Interrupted: this report covers the {stored} runs stored before the campaign was "
        f"stopped, of its {interrupted.planned} planned points. To run the rest (the stored "
        "runs are kept):"
    )


def _markdown(
    name: str,
    summary: str,
    sections: Sequence[tuple[str, list[tuple[str, Any]]]],
    base: Path,
    interrupted: Interrupted | None,
    stored: int,
) -> str:
    lines = [f"# Campaign {name}", ""]
    if interrupted is not None:
        text = interrupted_text(interrupted, stored)
        lines += [f"**{text}**", "", "```", interrupted.resume, "```", ""]
    lines += [summary, ""]
    for title, items in sections:
        lines += [f"## {title}", ""]
        for kind, body in items:
            if kind == "run":
                lines += [
                    f"**{body.point_id}** {body.who}, {body.settings}: {body.status} ({body.why})",
                    "",
                ]
                if body.figure is not None:
                    lines += [f"![{body.point_id}]({_rel(body.figure, base)})", ""]
                lines += ["```", body.repro, "```", ""]
            elif kind == "image":
                lines += [f"![{body[1]}]({_rel(body[0], base)})", ""]
            elif kind == "table":
                lines += [*_md_table(*body), ""]
            elif kind == "code":
                lines += ["```", str(body), "```", ""]
            else:
                lines += [str(body), ""]
    return "\n".join(lines)
