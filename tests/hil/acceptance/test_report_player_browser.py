"""An acceptance report.html with the players of two runs, opened from its file in headless
Chromium: each player paints its own run's warning at its own slider, independently."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest
from support.played import KINDS, write_played_run
from support.report_browser import cue_pixels, matching, opened, show_warning

from hil.acceptance.report import REPORT_HTML, render_html
from rlrws.common.display import CUE_RGB

pytestmark = pytest.mark.processes


def _evidence(folder: Path) -> dict[str, Any]:
    return {
        "kind": "run",
        "name": folder.name,
        "mode": "lockstep",
        "folder": str(folder),
        "ran": True,
        "error": None,
        "checks": [],
    }


def test_each_runs_player_paints_its_own_warning(tmp_path: Path) -> None:
    runs = [tmp_path / "evidence" / "runs" / name for name in ("a-lockstep", "b-lockstep")]
    for folder in runs:
        write_played_run(folder)
    requirement = {"id": "R", "text": "t", "rationale": "r", "passed": True}
    body = {
        "plan": {"name": "p", "description": "d"},
        "environment": {},
        "passed": True,
        "requirements": [{**requirement, "evidence": [_evidence(f) for f in runs]}],
    }
    (tmp_path / REPORT_HTML).write_text(render_html(tmp_path, body), encoding="utf-8")
    yellow, green = (
        next(i for i, k in enumerate(KINDS) if k[2:4] == (c, "ok")) for c in ("yellow", "green")
    )
    with opened(tmp_path / REPORT_HTML) as (page, errors):
        show_warning(page, "r0-e0", yellow)
        show_warning(page, "r0-e1", green)
        for player, band in (("r0-e0", "yellow"), ("r0-e1", "green")):
            pixels = cue_pixels(page, player)
            centre = pixels[pixels.shape[0] // 2, pixels.shape[1] // 2]
            assert matching(centre, CUE_RGB[band]), (player, band, centre)
        assert errors == []
