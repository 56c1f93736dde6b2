"""The reports' player data (`hil.writeup.player`) and the run's report.html that embeds it
(`hil.writeup.run_report.write_run_page`): written beside the run, equal to the warnings the
driver was shown, flagged warnings without colour, hold said in words."""

from __future__ import annotations

import csv
import json
import re
from pathlib import Path
from typing import Any

import pytest
from support.played import (
    FLAGGED_YELLOW_T_S,
    GREEN_HOLD_T_S,
    HOLD_T_S,
    KINDS,
    played_warnings,
    write_played_run,
)
from support.shared_runs import SharedRuns

from hil.sim.warning import SOLVED_STATUSES
from hil.writeup.player import read_player, warning_rows
from rlrws.common.display import CUE_JS, NO_COLOR, warning_cue

NO_ADVICE = {
    "degraded": "inputs stale or lost",
    "no_spat": "no signal timing for this lane",
    "invalid_input": "invalid inputs",
    "passed": "past the stop bar",
}
"""Why a warning gives no advice, as the player says it."""
DATA = re.compile(r'<script type="application/json" class="player-data">(.*?)</script>', re.S)


def page_players(page: str) -> list[dict[str, Any]]:
    """The player data embedded in a report page, as its script reads it."""
    return [json.loads(text) for text in DATA.findall(page)]


def test_a_run_written_up_has_a_report_page_embedding_its_player(tmp_path: Path) -> None:
    write_played_run(tmp_path)
    page = (tmp_path / "report.html").read_text(encoding="utf-8")
    assert "single-red (rlrws, compliant, lockstep, seed 1)" in page
    assert "RlrwsCue" in page and CUE_JS.read_text(encoding="utf-8").strip() in page
    assert "RlrwsPlayer" in page and "rlrws-player-config" in page
    assert "<script src" not in page and "http" not in page  # the file alone: nothing fetched
    assert page_players(page) == [read_player(tmp_path)]


def test_the_player_holds_each_warnings_own_colour_diameter_and_value(tmp_path: Path) -> None:
    write_played_run(tmp_path)
    (data,) = page_players((tmp_path / "report.html").read_text(encoding="utf-8"))
    rows = warning_rows(data)
    assert [r["t_s"] for r in rows] == [w.t_s for w in played_warnings()]
    for row, w in zip(rows, played_warnings(), strict=True):
        assert row["value"] == pytest.approx(w.value, abs=0.005)
        assert row["status"] == w.status and row["reason"] == w.reason
        assert row["advised_accel_mps2"] == pytest.approx(w.advised_accel_mps2, abs=0.005)
        if w.t_s == GREEN_HOLD_T_S:
            continue  # test_hold_is_said_in_words_and_never_green
        if w.status in SOLVED_STATUSES and w.color != NO_COLOR:
            assert (row["color"], row["diameter"]) == (w.color, round(w.diameter, 3))
        else:
            assert (row["color"], row["diameter"]) == (NO_COLOR, 0.0)
            assert row["flag"] == "no advice" and row["advice"] == NO_ADVICE[w.status]


def test_a_flagged_warning_carries_no_colour_even_when_its_warner_gave_one(
    tmp_path: Path,
) -> None:
    write_played_run(tmp_path)
    rows = {r["t_s"]: r for r in warning_rows(read_player(tmp_path) or {})}
    flagged = [t for t, _, _, status, _, _ in KINDS if status not in SOLVED_STATUSES]
    assert FLAGGED_YELLOW_T_S in flagged and len(flagged) == 5
    assert {(rows[t]["color"], rows[t]["diameter"]) for t in flagged} == {(NO_COLOR, 0.0)}


def test_the_player_opens_at_the_strongest_advice(tmp_path: Path) -> None:
    write_played_run(tmp_path)
    data = read_player(tmp_path) or {}
    opened = warning_rows(data)[data["start"]]
    assert (opened["t_s"], opened["value"], opened["color"]) == (5.0, 100.0, "red")
    page = (tmp_path / "report.html").read_text(encoding="utf-8")
    assert f'step="1" value="{data["start"]}"' in page


def test_hold_is_said_in_words_and_never_green(tmp_path: Path) -> None:
    write_played_run(tmp_path)
    rows = {r["t_s"]: r for r in warning_rows(read_player(tmp_path) or {})}
    hold, green_hold = rows[HOLD_T_S], rows[GREEN_HOLD_T_S]
    for r in (hold, green_hold):
        assert r["flag"] == "hold" and r["advice"] == "stay stopped, the light is not green"
    assert hold["color"] == "yellow"  # its own colour
    assert (green_hold["color"], green_hold["diameter"]) == (NO_COLOR, 0.0)  # never green
    others = [r for t, r in rows.items() if t not in (HOLD_T_S, GREEN_HOLD_T_S)]
    assert all(r["flag"] != "hold" for r in others)


def test_the_track_and_signal_are_sampled_small(tmp_path: Path) -> None:
    write_played_run(tmp_path)
    data = read_player(tmp_path) or {}
    track = data["track"]
    assert track["t_s"][:3] == [0.0, 0.5, 1.0] and track["t_s"][-1] == 12.0
    assert len(track["x_m"]) == len(track["lead_x_m"]) == len(track["t_s"]) == 25
    assert [state for _, _, state in data["signal"]] == ["G", "Y", "R"]
    assert (tmp_path / "player.json").stat().st_size < 4000


def test_a_run_written_up_without_its_figure_has_no_report_page(tmp_path: Path) -> None:
    write_played_run(tmp_path, figure=False)
    assert not (tmp_path / "report.html").exists() and read_player(tmp_path) is None


def test_a_player_file_that_is_not_one_is_refused_naming_it(tmp_path: Path) -> None:
    (tmp_path / "player.json").write_text('{"schema": "something/else"}')
    with pytest.raises(ValueError, match="player.json: not a player's data"):
        read_player(tmp_path)


@pytest.mark.hil
def test_a_real_runs_report_plays_the_warnings_it_recorded(shared_runs: SharedRuns) -> None:
    out = shared_runs.run_ok("single-red").out_dir
    (data,) = page_players((out / "report.html").read_text(encoding="utf-8"))
    with (out / "warnings.csv").open(encoding="utf-8") as f:
        recorded = list(csv.DictReader(f))
    rows = warning_rows(data)
    assert len(rows) == len(recorded) > 10
    for row, rec in zip(rows, recorded, strict=True):
        assert row["t_s"] == float(rec["t_s"]) and row["status"] == rec["status"]
        assert row["value"] == pytest.approx(float(rec["u"]), abs=0.006)
        assert row["color"] == (rec["color"] if rec["status"] in SOLVED_STATUSES else NO_COLOR)
        cue = warning_cue(float(rec["u"]))
        expected = 0.0 if row["color"] == NO_COLOR else cue.diameter
        assert row["diameter"] == pytest.approx(expected, abs=0.001)
    assert any(r["flag"] == "hold" for r in rows) and any(r["color"] == NO_COLOR for r in rows)
