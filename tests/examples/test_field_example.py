"""The example field drive of `examples/field`: its logs imported (`rlrws-hil import`) and replayed
(`rlrws-hil replay`) give the committed `expected_decisions.csv`.

Statuses, colours and decision times must match exactly. The values (u, the advised
acceleration) are compared to 1e-3: a replay on one machine is bit-exact (replay.json's
`max_abs_du == 0` for a rig recording), but the warner's QP runs in double precision on the
machine's BLAS and LAPACK, so another instruction set may change the last bits; 1e-3 is far
below the 0.5 and 1.0 steps the colour bands and advice are given in. A change of the warner's
decisions is a new file: `python examples/field/make_field_log.py --expected-only`."""

from __future__ import annotations

from pathlib import Path

import pytest
from support.scripts import load_script

from hil.recordings.field_import import read_pcap

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "field"
VALUE_TOLERANCE = 1e-3


def test_the_example_capture_is_wsmp_whose_every_frame_imports() -> None:
    capture = read_pcap(EXAMPLE / "radio.pcap")
    assert capture.skipped.total == 0 and len(capture.items) > 200
    assert (EXAMPLE / "radio.pcap").stat().st_size < 300_000


@pytest.mark.processes
def test_the_example_drive_replays_to_its_expected_decisions(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    script = load_script(EXAMPLE / "make_field_log.py")
    replayed = script.decision_rows(
        script.import_and_replay(EXAMPLE / "radio.pcap", EXAMPLE / "gps.nmea", tmp_path)
    )
    assert "radio.pcap: 328 frames imported, skipped no frame" in capsys.readouterr().out
    expected = script.read_decisions(EXAMPLE / "expected_decisions.csv")
    assert [r["t_s"] for r in replayed] == [r["t_s"] for r in expected]
    for got, want in zip(replayed, expected, strict=True):
        at = f"decision at t = {want['t_s']} s"
        assert (got["status"], got["color"]) == (want["status"], want["color"]), at
        for name in ("u", "advised_accel_mps2"):
            assert float(got[name]) == pytest.approx(float(want[name]), abs=VALUE_TOLERANCE), at
    assert {r["color"] for r in expected} >= {"none", "yellow"}  # the drive warns


def test_the_readme_names_each_command_the_test_runs() -> None:
    readme = (EXAMPLE / "README.md").read_text()
    for command in ("rlrws-hil import --pcap", "--nmea", "rlrws-hil replay", "--expected-only"):
        assert command in readme
