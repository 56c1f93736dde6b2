"""`rlrws-record --export-can`: a recording's CAN frames through python-can's writers, read
back by python-can's readers as they were, in Unix time."""

from __future__ import annotations

from datetime import UTC, datetime
from pathlib import Path

import can
import pytest

from rlrws.bus import mcap_format
from rlrws.bus.can_export import CanExportError, export_can
from rlrws.bus.can_zenoh import encode_can_frame
from rlrws.bus.envelope import Envelope
from rlrws.bus.recorder import McapSink
from rlrws.bus.recorder import main as recorder_main

EPOCH = datetime(2026, 6, 15, 14, 30, tzinfo=UTC)
FRAMES = [  # (delivered_s, key, arbitration id, data)
    (0.10, "can/vehicle", 0x100, bytes([0x9C, 0x09, 0, 0, 0, 0, 0, 0])),
    (0.12, "can/vehicle", 0x101, bytes([1, 2, 3])),
    (1.50, "can/vehicle", 0x3E8, bytes(8)),
]


def _recording(path: Path) -> Path:
    sink = McapSink(path, {"run_id": "t"}, mcap_format.epoch_ns(EPOCH))
    for seq, (t_s, key, can_id, data) in enumerate(FRAMES):
        frame = encode_can_frame(
            can.Message(arbitration_id=can_id, data=data, is_extended_id=False)
        )
        sink.write(Envelope("obu-sim", seq, t_s - 0.05, t_s, key), t_s, frame)
    sink.write(Envelope("rig", 9, 0.2, 0.2, "truth/signal"), 0.2, b"{}")  # not CAN: left out
    sink.finish()
    return path


@pytest.mark.parametrize("suffix", [".blf", ".asc"])
def test_the_frames_come_back_as_recorded_in_unix_time(tmp_path: Path, suffix: str) -> None:
    out = tmp_path / f"drive{suffix}"
    assert export_can(_recording(tmp_path / "run.mcap"), out) == len(FRAMES)
    # an ASC log's reader gives times from its start unless told to read them as written
    absolute = {"relative_timestamp": False} if suffix == ".asc" else {}
    read = list(can.LogReader(str(out), **absolute))
    assert [(m.arbitration_id, bytes(m.data)) for m in read] == [(i, d) for _t, _k, i, d in FRAMES]
    unix_s = [EPOCH.timestamp() + t for t, *_ in FRAMES]
    assert [m.timestamp for m in read] == pytest.approx(unix_s, abs=1e-5)
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(["run.mcap", out.name])


def test_a_bad_input_or_format_is_refused_and_nothing_is_written(tmp_path: Path) -> None:
    recording = _recording(tmp_path / "run.mcap")
    with pytest.raises(CanExportError, match=r"drive\.mf5: a CAN log is one of \.asc, \.blf"):
        export_can(recording, tmp_path / "drive.mf5")
    with pytest.raises(CanExportError, match="cannot read"):
        export_can(tmp_path / "none.mcap", tmp_path / "drive.blf")
    (tmp_path / "junk.mcap").write_bytes(bytes(range(256)))
    with pytest.raises(CanExportError, match="not a recording with CAN frames"):
        export_can(tmp_path / "junk.mcap", tmp_path / "drive.blf")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["junk.mcap", "run.mcap"]


def test_the_cli_writes_the_log_and_refuses_in_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    recording = _recording(tmp_path / "run.mcap")
    out = tmp_path / "drive.blf"
    assert recorder_main(["--export-can", str(out), "--from", str(recording)]) == 0
    assert f"3 CAN frames of {recording} written to {out}" in capsys.readouterr().out
    assert recorder_main(["--export-can", str(out), "--from", str(tmp_path / "x.mcap")]) == 2
    assert capsys.readouterr().err.count("\n") == 1
