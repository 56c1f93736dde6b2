"""The RSU fault kinds of docs/faults.md's "SPaT and MAP as deployments send them" in a
field stream: the example drive's capture with one kind injected
(`examples/field/inject_fault.py`: each SPaT and MAP decoded with the project's codec, given
to the kind as rsu-sim gives it, encoded again), imported with `rlrws-hil import` and
replayed with `rlrws-hil replay`, and the warner's answer to that kind as docs/faults.md
gives it.

The drive (`examples/field/drive-scenario.toml`, `expected_decisions.csv`): the ego on
signal group 2, 318 m from its bar at t = 1 s and 15 m/s, slowing as advised (-0.5 m/s²)
to 0.5 m/s at the drive's end (30 s), 92 m before the bar; group 2 green until 8 s, yellow
until 12 s, red after; group 4 (the cross road, its movements crossing 2's) red until
14 s, green after. The clean replay is `ok`, yellow, at every decision from 1 s. The
windows are where each kind matters: a content fault while the ego approaches (degraded
within 1 s of the start: `docs/faults.md` "SPaT and MAP as deployments send them",
`PF-SPAT-CONSISTENCY` of `hil/acceptance/plans/pre-field.toml`), the crossing green while
group 4 is green (group 2 shown green at the ego's red), the dropped yellow across the
yellow, the unknown end on the red the ego stops for.
"""

from __future__ import annotations

from dataclasses import dataclass
from datetime import datetime
from pathlib import Path

import pytest
from support.scripts import load_script

from hil.recordings.field_import import read_pcap
from rlrws.messages.faults import FaultSpec
from rlrws.messages.warning import WarningMessage

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "field"
make_field_log = load_script(EXAMPLE / "make_field_log.py")
inject_fault = load_script(EXAMPLE / "inject_fault.py")
UTC_EPOCH = datetime.fromisoformat(make_field_log.UTC_EPOCH)
DRIVE_END_S = 30.0
RED_FROM_S = 12.0
"""Group 2's red starts (drive-scenario.toml)."""
DETECTION_BOUND_S = 1.0
"""A content fault is `degraded` within this of its start (PF-SPAT-CONSISTENCY)."""
VALUE_TOLERANCE = 1e-3
"""As tests/examples/test_field_example.py: the kernels' last bits on another CPU."""


@dataclass(frozen=True)
class Replayed:
    """One faulted drive replayed: its decisions, and when the first frame the fault
    changed arrived (on the drive's clock)."""

    warnings: list[WarningMessage]
    changed_from_s: float

    def after(self, t_s: float, until_s: float = DRIVE_END_S) -> list[WarningMessage]:
        return [w for w in self.warnings if t_s < w.t_s <= until_s]


def _replay(tmp_path: Path, spec: FaultSpec) -> Replayed:
    capture = tmp_path / "radio.pcap"
    inject_fault.inject(EXAMPLE / "radio.pcap", spec, UTC_EPOCH, capture)
    clean, faulted = read_pcap(EXAMPLE / "radio.pcap").items, read_pcap(capture).items
    changed = next(f for c, f in zip(clean, faulted, strict=True) if c.payload != f.payload)
    warnings = make_field_log.import_and_replay(capture, EXAMPLE / "gps.nmea", tmp_path)
    return Replayed(warnings, changed.unix_s - UTC_EPOCH.timestamp())


def _decision(w: WarningMessage) -> str:
    return f"t = {w.t_s} s: {w.status} {w.color} {w.advised_accel_mps2:+.2f} ({w.reason})"


@pytest.mark.processes
@pytest.mark.parametrize(
    ("spec", "reason"),
    [
        pytest.param(
            FaultSpec(kind="spat-min-above-max", start_s=4.0, duration_s=6.0),
            "spat of intersection 1821 signal group 2: minEndTime",
            id="spat-min-above-max",
        ),
        pytest.param(
            FaultSpec(kind="spat-end-jump", start_s=4.0, duration_s=6.0),
            "spat end jump: signal group 2",
            id="spat-end-jump",
        ),
        pytest.param(
            FaultSpec(kind="spat-conflicting-green", start_s=16.0, duration_s=6.0),
            "spat conflict: signal groups 2 and",
            id="spat-conflicting-green",
        ),
        pytest.param(
            FaultSpec(kind="spat-skip-yellow", target=2, start_s=6.0, duration_s=8.0),
            "spat skipped yellow: signal group 2",
            id="spat-skip-yellow",
        ),
    ],
)
def test_a_spat_the_warner_cannot_trust_is_degraded_within_1_s_and_never_green(
    tmp_path: Path, spec: FaultSpec, reason: str
) -> None:
    run = _replay(tmp_path, spec)
    in_window = [w for w in run.warnings if spec.active(w.t_s)]
    degraded = [w for w in in_window if w.status == "degraded"]
    assert degraded, [_decision(w) for w in in_window]
    first = degraded[0]
    assert first.t_s <= spec.start_s + DETECTION_BOUND_S, _decision(first)
    assert first.reason.startswith(reason), _decision(first)
    for w in in_window:
        assert w.color != "green" and w.advised_accel_mps2 <= 0.0, _decision(w)
        if w.status == "degraded":
            assert (w.color, w.advised_accel_mps2) == ("none", 0.0), _decision(w)


@pytest.mark.processes
@pytest.mark.parametrize(
    "spec",
    [
        # the red the ego stops for sent with an unknown end from its first SPaT on
        pytest.param(
            FaultSpec(kind="spat-end-unknown", target=2, start_s=10.0), id="the-whole-red"
        ),
        # pre-field's form: every group's red, from a window that starts inside the red
        pytest.param(
            FaultSpec(kind="spat-end-unknown", start_s=15.5),
            id="from-mid-red",
        ),
    ],
)
def test_a_red_of_unknown_end_gets_stop_warnings_at_every_decision_until_the_ego_stops(
    tmp_path: Path, spec: FaultSpec
) -> None:
    run = _replay(tmp_path, spec)
    assert run.changed_from_s >= RED_FROM_S
    for w in run.after(run.changed_from_s):
        assert w.status == "ok", _decision(w)
        assert w.color in ("yellow", "red") and w.advised_accel_mps2 <= 0.0, _decision(w)
        assert "unknown end" in w.reason, _decision(w)
    assert run.warnings[-1].t_s == DRIVE_END_S
    assert run.warnings[-1].diagnostics["ego_v_mps"] < 1.0  # the warnings lasted to the stop


@pytest.mark.processes
def test_signal_group_zero_on_a_lane_the_ego_does_not_take_leaves_its_advice_as_clean(
    tmp_path: Path,
) -> None:
    run = _replay(tmp_path, FaultSpec(kind="map-signal-group-zero", target=4, start_s=2.0))
    clean = make_field_log.read_decisions(EXAMPLE / "expected_decisions.csv")
    replayed = make_field_log.decision_rows(run.warnings)
    assert [r["t_s"] for r in replayed] == [r["t_s"] for r in clean]
    for got, want, w in zip(replayed, clean, run.warnings, strict=True):
        assert (got["status"], got["color"]) == (want["status"], want["color"]), _decision(w)
        for name in ("u", "advised_accel_mps2"):
            assert float(got[name]) == pytest.approx(float(want[name]), abs=VALUE_TOLERANCE)


@pytest.mark.processes
def test_signal_group_zero_on_the_ego_lane_is_no_signal_to_warn_for(tmp_path: Path) -> None:
    run = _replay(tmp_path, FaultSpec(kind="map-signal-group-zero", target=2, start_s=2.0))
    decisions = run.after(run.changed_from_s)
    assert decisions
    for w in decisions:
        assert (w.status, w.color, w.advised_accel_mps2) == ("no_spat", "none", 0.0), _decision(w)
        assert "no signal group" in w.reason, _decision(w)


def test_a_window_after_the_drive_rewrites_the_capture_byte_for_byte(tmp_path: Path) -> None:
    out = tmp_path / "radio.pcap"
    spec = FaultSpec(kind="spat-end-jump", start_s=DRIVE_END_S + 1.0)
    counts = inject_fault.inject(EXAMPLE / "radio.pcap", spec, UTC_EPOCH, out)
    assert dict(counts) == {"kept": 328}
    assert out.read_bytes() == (EXAMPLE / "radio.pcap").read_bytes()


def test_frames_a_fault_withholds_are_left_out_and_counted(tmp_path: Path) -> None:
    out = tmp_path / "radio.pcap"
    spec = FaultSpec(kind="rsu-outage", start_s=10.0, duration_s=2.0)
    counts = inject_fault.inject(EXAMPLE / "radio.pcap", spec, UTC_EPOCH, out)
    kept = [i.unix_s - UTC_EPOCH.timestamp() for i in read_pcap(out).items]
    assert counts["withheld"] == 22 and counts["kept"] == 328 - 22  # 20 SPaTs, 2 MAPs
    assert len(kept) == counts["kept"] and not any(spec.active(t) for t in kept)


@pytest.mark.parametrize(
    ("argv", "says"),
    [
        (["gnss-outage", "--start", "1"], "'gnss-outage' at rsu: it is applied at obu"),
        (["spat-min-above-max", "--start", "1", "--params", "{ by_s = -1 }"], "by_s"),
        (["spat-end-jump", "--start", "-1"], "start_s"),
    ],
)
def test_a_fault_that_does_not_apply_is_an_error_and_writes_nothing(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], argv: list[str], says: str
) -> None:
    out = tmp_path / "radio.pcap"
    common = [str(EXAMPLE / "radio.pcap"), "--utc-epoch", make_field_log.UTC_EPOCH]
    assert inject_fault.main([*common, *argv, "--out", str(out)]) == 2
    assert says in capsys.readouterr().err
    assert not out.exists()
