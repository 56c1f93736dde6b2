"""A run's report.html opened from its file in headless Chromium: moving the player's slider
to a warning paints that warning's own colour (`CUE_RGB`) and diameter, a flagged warning
paints no colour at all, and hold is said in words."""

from __future__ import annotations

from pathlib import Path

import pytest
from support.played import GREEN_HOLD_T_S, HOLD_T_S, KINDS, write_played_run
from support.report_browser import (
    assert_verdicts_coloured,
    cue_pixels,
    matching,
    opened,
    show_warning,
)

from hil.sim.warning import SOLVED_STATUSES
from hil.writeup.player import read_player, warning_rows
from rlrws.common.display import CUE_RGB, NO_COLOR

pytestmark = pytest.mark.processes

CUE_PX = 160
"""The cue canvas's side (templates/player.html): the largest circle's diameter."""


@pytest.fixture(scope="module")
def report(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("played")
    write_played_run(out)
    return out


def test_the_slider_paints_each_warnings_own_colour_and_diameter(report: Path) -> None:
    data = read_player(report) or {}
    rows = warning_rows(data)
    with opened(report / "report.html") as (page, errors):
        assert rows[data["start"]]["color"] == "red"  # it opens at the strongest advice
        first = cue_pixels(page, "run")
        assert matching(first[first.shape[0] // 2, first.shape[1] // 2], CUE_RGB["red"])
        for index, row in enumerate(rows):
            show_warning(page, "run", index)
            pixels = cue_pixels(page, "run")
            height, width = pixels.shape[:2]  # the canvas, give or take a pixel of layout
            assert abs(height - CUE_PX) <= 1 and abs(width - CUE_PX) <= 1
            middle = pixels[height // 2]
            if row["color"] == NO_COLOR:
                for rgb in CUE_RGB.values():  # no band's colour anywhere: no circle
                    assert not matching(pixels, rgb).any(), (row, rgb)
                continue
            rgb = CUE_RGB[row["color"]]
            assert matching(middle[width // 2], rgb), row
            width_px = int(matching(middle, rgb).sum())
            assert abs(width_px - row["diameter"] * CUE_PX) <= 2, (row, width_px)
        assert errors == []


def test_a_flagged_warning_with_a_colour_paints_none_and_hold_is_in_words_never_green(
    report: Path,
) -> None:
    flagged_yellow = next(
        i for i, k in enumerate(KINDS) if k[2] == "yellow" and k[3] not in SOLVED_STATUSES
    )
    holds = [i for i, k in enumerate(KINDS) if k[0] in (HOLD_T_S, GREEN_HOLD_T_S)]
    with opened(report / "report.html") as (page, errors):
        show_warning(page, "run", flagged_yellow)
        pixels = cue_pixels(page, "run")
        assert not any(matching(pixels, rgb).any() for rgb in CUE_RGB.values())
        assert page.text_content('[data-field="flag"]') == "no advice"
        for index in holds:
            show_warning(page, "run", index)
            assert page.text_content('[data-field="flag"]') == "hold"
            assert "stay stopped" in (page.text_content('[data-field="advice"]') or "")
            assert not matching(cue_pixels(page, "run"), CUE_RGB["green"]).any()
        assert errors == []


def test_the_run_report_shows_its_figure_units_and_a_coloured_verdict(report: Path) -> None:
    with opened(report / "report.html") as (page, errors):
        assert_verdicts_coloured(page, {"PASS"})
        width = page.eval_on_selector('img[src="figure.png"]', "img => img.naturalWidth")
        assert width > 100  # the run's figure, loaded from beside the report
        assert "peak decel (m/s²)" in (page.text_content("body") or "")
        assert errors == []
