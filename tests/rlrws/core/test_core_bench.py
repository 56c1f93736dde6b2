"""`rlrws.bench` on a one-approach set: the numbers the rig merges exist and are sane.

No timing is asserted (timings are what the benchmark reports, not pass/fail)."""

import json
import math
from pathlib import Path

import pytest

from rlrws import bench

REQUIRED = (
    "mpc_qp_ms_p50",
    "mpc_qp_ms_p99",
    "mpc_ipopt_ms_p50",
    "mpc_speedup",
    "mpc_max_abs_u_diff",
    "ukf_update_ms_p50",
    "prediction_10s_ms_p50",
    "cycle_ms_p50",
    "cycle_ms_p99",
)


def test_core_bench_writes_the_required_numbers(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    monkeypatch.setattr(bench, "APPROACHES", bench.APPROACHES[:1])
    monkeypatch.setattr(bench, "DURATION_S", 12.0)
    out = tmp_path / "bench.json"
    assert bench.main(["--json", str(out)]) == 0
    numbers = json.loads(out.read_text())
    for key in REQUIRED:
        assert math.isfinite(numbers[key]) and numbers[key] > 0.0, key
    assert numbers["mpc_problems"] == 12.0
    assert numbers["mpc_max_abs_u_diff"] <= 1e-3
    assert numbers["mpc_qp_failures"] == 0.0
    assert numbers["mpc_speedup"] == pytest.approx(
        numbers["mpc_ipopt_ms_p50"] / numbers["mpc_qp_ms_p50"]
    )


def test_table_marks_missed_targets() -> None:
    table = bench._table({"mpc_speedup": 5.0, "cycle_ms_p50": 2.0})
    cells = [str(c) for c in table.columns[2]._cells]
    assert "MISSED" in cells[0] and "met" in cells[1]
