"""The paper-faults bench turns one campaign's rows and wall time into its figures."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest

from hil.campaign import paper_faults_bench
from hil.campaign.campaign import CampaignResult


def test_figures_come_from_the_campaigns_rows(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    calls: list[tuple[Any, ...]] = []
    clock = iter([100.0, 190.0])  # 90 s of wall time

    def fake_run_campaign(source: str, out_dir: Path, **kwargs: Any) -> CampaignResult:
        calls.append((source, out_dir, kwargs["workers"]))
        rows = [{"status": "passed"}] * 3 + [{"status": "failed"}] * 6
        return CampaignResult(out_dir, rows, [], False, out_dir / "report.html", {})

    monkeypatch.setattr(paper_faults_bench, "run_campaign", fake_run_campaign)
    figures = paper_faults_bench.run_paper_faults_bench(tmp_path, clock=lambda: next(clock))
    assert calls == [("paper-faults", tmp_path / "paper-faults", 2)]
    assert figures["points"] == 9
    assert figures["wall_s"] == pytest.approx(90.0)
    assert figures["runs_per_hour"] == pytest.approx(9 / 90.0 * 3600.0)
    assert figures["wall_s_per_810_points"] == pytest.approx(90.0 * 810 / 9)
    assert figures["outcomes"] == {"failed": 6, "passed": 3}
    assert figures["interrupted"] is False
