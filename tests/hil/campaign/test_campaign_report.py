"""The report: heatmaps over two factors, bars, break points, worst runs, throughput."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from support.report_browser import assert_verdicts_coloured, opened

from hil.campaign.report import (
    Interrupted,
    _levels,
    bars,
    heatmaps,
    label_color,
    worse_than_unaided,
    worst_runs,
    write_report,
)
from hil.sim.trajectory import TrajectoryRow, write_trajectory


def _row(pid: str, latency: float, seed: int, violation: bool, status: str) -> dict[str, object]:
    checks = [{"name": "no red light violation", "passed": not violation}]
    return {
        "point_id": pid, "phase": "design", "status": status, "scenario": "single-red",
        "warner": "rlrws", "driver": "compliant", "seed": seed, "link.latency_s": latency,
        "red_light_violation": violation, "warning_quality.missed": False,
        "warning_quality.accel_advice_when_stop_needed_s": 1.0 if violation else 0.0,
        "acceptance.checks": json.dumps(checks), "peak_decel_mps2": 1.0 + latency,
        "run_dir": f"/nowhere/{pid}", "repro": f"rlrws-hil run {pid}.toml",
    }  # fmt: skip


def test_worst_runs_put_errors_first_then_most_failed_checks() -> None:
    rows = [_row("ok", 0.1, 1, False, "passed"), _row("bad", 3.0, 1, True, "failed"),
            {"point_id": "err", "status": "error", "error": "crash"}]  # fmt: skip
    assert [r["point_id"] for r in worst_runs(rows)] == ["err", "bad", "ok"]


def test_many_values_are_binned() -> None:
    rows = [{"x": k / 10} for k in range(20)]
    levels, names = _levels(rows, "x")
    assert len(names) == 6 and set(levels) == set(names)


def test_the_report_has_every_section(tmp_path: Path) -> None:
    rows = [
        _row(f"p{k}", lat, seed, lat > 1, "failed" if lat > 1 else "passed")
        for k, (lat, seed) in enumerate([(0.15, 1), (0.15, 2), (3.0, 1), (3.0, 2)])
    ]
    breaks = [{"group": "single-red / rlrws / compliant", "factor": "link.latency_s",
               "check": "no red light violation", "last_pass": 1.2, "last_pass_run": "p0",
               "first_fail": 1.9, "first_fail_run": "p2", "note": "bracketed"}]  # fmt: skip
    md, page = write_report(
        tmp_path, rows, ["link.latency_s", "seed"], breaks, {"runs_per_hour": 1234.5}, "t"
    )
    text = md.read_text()
    for part in ("## Envelope", "envelope.png", "bars-link-latency-s.png", "## Break points",
                 "| 1.2 | p0 | 1.9 | p2 |", "## Worst runs", "rlrws-hil run p2.toml",
                 "## Throughput", "1234.5", "4 runs: 2 passed, 2 failed, 0 error"):  # fmt: skip
        assert part in text, part
    assert text.index("**p2**") < text.index("**p3**")
    assert "**p0**" not in text and "**p1**" not in text  # passed runs are not among the worst
    assert (tmp_path / "report-figures" / "envelope.png").stat().st_size > 1000
    assert '<img src="report-figures/envelope.png"' in page.read_text()


def test_a_worst_run_without_a_figure_gets_one_drawn_from_its_trajectory(tmp_path: Path) -> None:
    """Campaign runs draw no figure.png (`keep_figures` false); the report draws the worst
    runs' from their trajectory.csv, and skips a run that left none."""
    drawn, lost = tmp_path / "runs" / "drawn", tmp_path / "runs" / "lost"
    lost.mkdir(parents=True)
    write_trajectory(
        drawn / "trajectory.csv",
        [TrajectoryRow(t_s=k / 10, x_m=k * 2.0, v_mps=20.0, a_mps2=0.0, signal="R", u=10.0,
                       color="yellow") for k in range(1, 50)],
    )  # fmt: skip
    rows = [
        {**_row("drawn", 0.15, 1, True, "failed"), "run_dir": str(drawn), "mode": "lockstep"},
        {**_row("lost", 3.0, 1, True, "failed"), "run_dir": str(lost), "mode": "lockstep"},
    ]
    md, _ = write_report(tmp_path, rows, ["link.latency_s"], [], {}, "t")
    assert (drawn / "figure.png").stat().st_size > 1000
    assert not (lost / "figure.png").exists()
    assert md.read_text().count("figure.png") == 1


def test_the_runs_worse_than_unaided_are_counted_listed_and_named_among_the_worst(
    tmp_path: Path,
) -> None:
    rows = [_row(f"p{k}", lat, 1, k == 2, "passed") for k, lat in enumerate((0.1, 0.2, 0.5, 1.0))]
    verdicts = ("better", "same", "worse")
    for row, verdict in zip(rows, verdicts, strict=False):  # p3: no pair (a run of no warner)
        row["vs_unaided.verdict"] = verdict
        row["vs_unaided.worse"] = verdict == "worse"
        row["vs_unaided.reason"] = "adds a red-light violation" if verdict == "worse" else "-"
    assert [r["point_id"] for r in worse_than_unaided(rows)] == ["p2"]
    md, page = write_report(tmp_path, rows, ["link.latency_s"], [], {}, "t")
    text = md.read_text()
    assert "## Against the unaided runs" in text
    assert "1 better, 1 same, 1 worse, 1 without a pair" in text
    assert (
        "| run | scenario | warner | driver | seed | link latency (s) | worse than unaided |"
        in text
    )
    assert "| p2 | single-red | rlrws | compliant | 1 | 0.5 | adds a red-light violation |" in text
    assert "| p1 |" not in text
    assert "worse than unaided: adds a red-light violation" in text  # among the worst runs
    assert "<th>worse than unaided</th>" in page.read_text()


def test_heatmap_labels_are_white_on_dark_cells_and_black_on_light_ones() -> None:
    cells = [(0.15, 1), (0.15, 2), (3.0, 1), (3.0, 2)]
    rows = [
        _row(f"p{k}", lat, seed, lat > 1, "failed" if lat > 1 else "passed")
        for k, (lat, seed) in enumerate(cells)
    ]
    figure = heatmaps(rows, "link.latency_s", "seed")
    violations = figure.axes[0]  # red-light violations: 0% at 0.15 s, 100% at 3 s
    colours = {t.get_text(): t.get_color() for t in violations.texts}
    assert colours == {"0%": "black", "100%": "white"}
    assert violations.get_xlabel() == "link latency (s)"
    assert label_color(float("nan")) == "black"


def test_the_bars_legend_covers_no_bar() -> None:
    rows = [_row(f"p{k}", lat, 1, lat > 1, "passed") for k, lat in enumerate((0.1, 3.0))]
    figure = bars(rows, "link.latency_s")
    figure.canvas.draw()
    ax = figure.axes[0]
    legend = ax.get_legend().get_window_extent()
    assert legend.x0 >= ax.get_window_extent().x1  # beside the axes, not over them
    assert legend.x1 <= figure.bbox.x1  # and inside the figure


def test_a_small_campaign_that_passed_lists_no_worst_run_and_names_its_columns(
    tmp_path: Path,
) -> None:
    rows = [_row(f"p{k}", lat, 1, False, "passed") for k, lat in enumerate((0.1, 0.2))]
    throughput = {"points": 2, "wall_s": 12.5, "runs_per_hour": 576.0}
    md, page = write_report(tmp_path, rows, ["link.latency_s"], [], throughput, "t")
    text = md.read_text()
    assert "None: every run passed" in text and "**p0**" not in text
    assert "| wall time (s) | 12.5 |" in text
    html = page.read_text()
    assert "<td>wall time (s)</td>" in html and "wall_s" not in html
    assert "INTERRUPTED" not in html


def test_an_interrupted_campaigns_report_says_so_and_how_to_resume(tmp_path: Path) -> None:
    rows = [_row("p0", 0.1, 1, False, "passed")]
    resume = "rlrws-hil campaign c.toml --out /o --resume"
    md, page = write_report(
        tmp_path, rows, ["link.latency_s"], [], {}, "t", interrupted=Interrupted(8, resume)
    )
    html = page.read_text()
    assert 'Campaign t: <span class="verdict error">INTERRUPTED</span>' in html
    assert "covers the 1 runs stored before the campaign was stopped, of its 8" in html
    assert f"<pre>{resume}</pre>" in html
    assert f"```\n{resume}\n```" in md.read_text()


@pytest.mark.processes
def test_the_report_opens_in_a_browser_with_its_figures_and_coloured_verdicts(
    tmp_path: Path,
) -> None:
    rows = [
        _row(f"p{k}", lat, seed, lat > 1, "failed" if lat > 1 else "passed")
        for k, (lat, seed) in enumerate([(0.15, 1), (0.15, 2), (3.0, 1), (3.0, 2)])
    ]
    rows.append({"point_id": "err", "status": "error", "error": "ProcessDied: warner died"})
    _, page_file = write_report(tmp_path, rows, ["link.latency_s", "seed"], [], {}, "t")
    with opened(page_file) as (page, errors):
        assert_verdicts_coloured(page, {"PASS", "FAIL", "ERROR"})
        sizes = page.eval_on_selector_all("figure img", "imgs => imgs.map(i => i.naturalWidth)")
        assert sizes and all(width > 100 for width in sizes)  # every figure loaded
        assert errors == []
