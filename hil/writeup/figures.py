"""The paper's four-panel run figure: space-time with signal colours, speed, acceleration,
warning; the proposed warner's run drawn against its comparisons. A run whose warner
published its predictions gets a fifth panel: the lead prediction error by horizon.

Uses matplotlib's object API on the Agg canvas (no pyplot state), so figures can be drawn
from worker processes and tests without a display.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch

from hil.sim.trajectory import TrajectoryRow
from rlrws.common.params import ColorBands

SIGNAL_COLORS = {"G": "tab:green", "Y": "gold", "R": "tab:red"}
SPACE_TIME_BEYOND_M = 100.0
HORIZON_COLORS = ("tab:blue", "tab:orange", "tab:purple", "tab:brown")
SIGNAL_NAMES = {"G": "green", "Y": "yellow", "R": "red"}
BAND_ALPHA = {"yellow": 0.12, "red": 0.08}
WARNING_LABEL = "warning value u (−20..100)"
"""The warner's output u: below 0 no warning applies, the bands colour what the driver sees."""


@dataclass(frozen=True, slots=True)
class FigureSeries:
    """One run in the figure. `kinematics` draws it in the first three panels, `warning` in
    the last (the paper draws the SUMO-default ego's motion but only the baseline's warning).
    """

    label: str
    rows: Sequence[TrajectoryRow]
    color: str
    kinematics: bool = True
    warning: bool = True
    show_lead: bool = False


def signal_spans(rows: Sequence[TrajectoryRow]) -> list[tuple[float, float, str]]:
    """(start_s, end_s, state) runs of the same signal state, each ending where the next starts."""
    spans: list[tuple[float, float, str]] = []
    for row in rows:
        if spans:
            start, _, state = spans[-1]
            spans[-1] = (start, row.t_s, state)
        if not spans or spans[-1][2] != row.signal:
            spans.append((row.t_s, row.t_s, row.signal))
    return spans


def _space_time(ax: Axes, series: Sequence[FigureSeries]) -> None:
    signal_rows = next((s.rows for s in series if s.rows), ())
    spans = signal_spans(signal_rows)
    for start, end, state in spans:
        ax.hlines(0.0, start, end, colors=SIGNAL_COLORS[state], linewidth=6)
    for state in dict.fromkeys(state for _, _, state in spans):
        # the bar's colours in the legend, once each, in the order the run met them
        label = f"stop bar, {SIGNAL_NAMES[state]} signal"
        ax.add_line(Line2D([], [], color=SIGNAL_COLORS[state], linewidth=6, label=label))
    drawn = [s for s in series if s.kinematics and s.rows]
    for s in drawn:
        t = [r.t_s for r in s.rows]
        ax.plot(t, [r.x_m for r in s.rows], color=s.color, label=s.label)
        if s.show_lead:
            lead = [(r.t_s, r.lead_x_m) for r in s.rows if r.lead_x_m is not None]
            if lead:
                ax.plot(*zip(*lead, strict=True), color="black", linestyle="--", label="lead")
    if drawn:
        # the ego's side of the bar; a lead far beyond it would squash the approach
        ego_x = [r.x_m for s in drawn for r in s.rows]
        ax.set_ylim(min(ego_x) - 20.0, max(max(ego_x), 0.0) + SPACE_TIME_BEYOND_M)
    ax.set_ylabel("position to stop bar (m)")


def _kinematic(ax: Axes, series: Sequence[FigureSeries], field: str, ylabel: str) -> None:
    for s in series:
        if s.kinematics:
            ax.plot([r.t_s for r in s.rows], [getattr(r, field) for r in s.rows], color=s.color)
    ax.set_ylabel(ylabel)


def _warning(ax: Axes, series: Sequence[FigureSeries]) -> list[Patch]:
    """The warning panel; returns the bands' legend entries (stronger than their faint fill,
    which would be hard to tell apart in the legend)."""
    bands = ColorBands()
    yellow = f"yellow band ({bands.yellow_from:g} ≤ u ≤ {bands.red_above:g})"
    red = f"red band (u > {bands.red_above:g})"
    ax.axhspan(bands.yellow_from, bands.red_above, color="gold", alpha=BAND_ALPHA["yellow"])
    ax.axhspan(bands.red_above, 100.0, color="tab:red", alpha=BAND_ALPHA["red"])
    for s in series:
        points = [(r.t_s, r.u) for r in s.rows if r.u is not None]
        if s.warning and points:
            ax.step(*zip(*points, strict=True), where="post", color=s.color, label=s.label)
    ax.set_ylim(-22.0, 102.0)
    ax.set_ylabel(WARNING_LABEL)
    return [
        Patch(color="gold", alpha=0.4, label=yellow),
        Patch(color="tab:red", alpha=0.3, label=red),
    ]


def _prediction_error(ax: Axes, errors: Mapping[str, Sequence[tuple[float, float]]]) -> None:
    for (label, points), color in zip(errors.items(), HORIZON_COLORS, strict=False):
        if points:
            ax.plot(*zip(*points, strict=True), marker=".", color=color, label=label)
    ax.set_ylabel("lead prediction error (m)")


def plot_four_panel(
    series: Sequence[FigureSeries],
    out_path: Path,
    title: str,
    prediction_errors: Mapping[str, Sequence[tuple[float, float]]] | None = None,
) -> Path:
    """Draw the figure to `out_path` (PNG). The first series' signal colours the stop bar.
    `prediction_errors`: a fifth panel, the warner's lead prediction error by horizon (label:
    (time the prediction was made, |error| m) points; `hil.judge.prediction_quality`)."""
    if not series:
        raise ValueError(f"{title}: no runs to draw")
    panels = 5 if prediction_errors else 4
    fig = Figure(figsize=(8.0, 2.5 * panels))
    FigureCanvasAgg(fig)
    axes = fig.subplots(panels, 1, sharex=True)
    # fixed margins: a constrained layout would take half of the figure's 0.7 s, every run
    fig.subplots_adjust(left=0.1, right=0.97, bottom=0.05, top=0.95, hspace=0.1)
    _space_time(axes[0], series)
    _kinematic(axes[1], series, "v_mps", "speed (m/s)")
    _kinematic(axes[2], series, "a_mps2", "acceleration (m/s²)")
    bands = _warning(axes[3], series)
    legends: list[tuple[Axes, str, list[Patch]]] = [
        (axes[0], "lower right", []),
        (axes[3], "upper left", bands),
    ]
    if prediction_errors:
        _prediction_error(axes[4], prediction_errors)
        legends.append((axes[4], "upper left", []))
    axes[-1].set_xlabel("time (s)")
    for ax in axes:
        ax.grid(True, alpha=0.3)
    # the approach rises from the lower left to the bar at the top: the lower right is free
    for ax, loc, extra in legends:
        handles = [*ax.get_legend_handles_labels()[0], *extra]
        if handles:
            ax.legend(handles=handles, loc=loc, fontsize="small")
    fig.suptitle(title)
    out_path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out_path, dpi=100)
    return out_path
