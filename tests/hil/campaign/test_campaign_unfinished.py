"""What a campaign says of the unfinished runs in its folder (a point's run whose process was
killed: no run.json) and what it does about them."""

from __future__ import annotations

import io
from pathlib import Path

from rich.console import Console

from hil.campaign.campaign import say_unfinished_points
from hil.writeup.run_folder import claim_run_folder, write_run_json


def test_each_unfinished_point_is_said_with_whether_it_runs_again(tmp_path: Path) -> None:
    for point in ("design", "stored", "gone", "ended"):
        claim_run_folder(tmp_path / point).release()
    write_run_json(tmp_path / "ended", "passed", "ok")
    buf = io.StringIO()
    console = Console(file=buf, width=80)
    say_unfinished_points(console, tmp_path, {"design", "stored"}, {"stored": {}}, search=False)
    lines = buf.getvalue().splitlines()
    assert lines == [
        f"unfinished run in {tmp_path / 'design'} (no run.json): its point runs again",
        f"unfinished run in {tmp_path / 'gone'} (no run.json): not a point of this campaign, "
        "left as it is",
        f"unfinished run in {tmp_path / 'stored'} (no run.json): its point is stored as "
        "finished, not run again; left as it is",
    ]
    buf.truncate(0)
    buf.seek(0)
    say_unfinished_points(console, tmp_path, set(), {}, search=True)
    assert "runs again if the search reaches its point" in buf.getvalue()
