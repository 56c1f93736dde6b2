"""Make the example field drive of `examples/field` with the rig itself, and its expected
decisions.

    python examples/field/make_field_log.py                  # all of it, from a rig run
    python examples/field/make_field_log.py --expected-only  # expected_decisions.csv again

The drive is a short rig run (`drive-scenario.toml`: the ego alone meets a green turning
red, 30 s). What the warner heard in it, as its recording holds it, is written out as a
vehicle's equipment would have logged it:

- `radio.pcap`: every V2X frame the OBU received (SPaT, MAP) as a DSRC radio's capture port
  gives it: Ethernet, WSMP (IEEE 1609.3-2016, channel 172) under the frame's PSID, its data
  an IEEE 1609.2 unsecuredData around the MessageFrame (signed data would not be
  reproducible: ECDSA signatures differ at every signing), at its arrival time;
- `gps.nmea`: every GNSS fix the OBU gave (the ego's BSM on `obu/gnss`) as an RMC sentence.

Then `rlrws-hil import` and `rlrws-hil replay` turn the two files into the warner's
decisions, written to `expected_decisions.csv` (`decision_rows`): what
`tests/examples/test_field_example.py` checks a replay against. A change of the warner's
decisions is a new `expected_decisions.csv` made with `--expected-only`, which leaves the
logs as they are.
"""

from __future__ import annotations

import argparse
import csv
import io
import json
import sys
import tempfile
from collections.abc import Sequence
from datetime import datetime, timedelta
from pathlib import Path

from hil.cli.main import main as rlrws_hil
from hil.recordings.radio_capture import write_wsmp_capture
from hil.recordings.warner_replay import WARNINGS_JSONL, Recorded, read_recording
from hil.run.participants import RECORDING_FILE
from rlrws.bus import keys
from rlrws.j2735.codec import decode_frame
from rlrws.messages.warning import WarningMessage

HERE = Path(__file__).resolve().parent
SCENARIO = HERE / "drive-scenario.toml"
CAPTURE = HERE / "radio.pcap"
NMEA = HERE / "gps.nmea"
EXPECTED = HERE / "expected_decisions.csv"
UTC_EPOCH = "2026-06-15T14:30:00Z"
"""The drive's t = 0 (the scenario's utc_t0), given to `rlrws-hil import --utc-epoch`."""
COLUMNS = ("t_s", "status", "color", "u", "advised_accel_mps2", "reason")
KNOTS_MPS = 1852.0 / 3600.0


def write_capture(rec: Recorded, path: Path) -> int:
    """The V2X frames of `rec` as WSMP over Ethernet, at their arrival times; how many."""
    epoch_s = rec.utc_epoch.timestamp()
    frames = [(epoch_s + t_s, payload) for t_s, key, payload in rec.inputs if key == keys.OBU_V2X]
    return write_wsmp_capture(path, frames)


def _checksummed(body: str) -> str:
    check = 0
    for ch in body:
        check ^= ord(ch)
    return f"${body}*{check:02X}"


def _ddmm(deg: float, width: int) -> str:
    whole = int(abs(deg))
    return f"{whole:0{width}d}{(abs(deg) - whole) * 60.0:08.5f}"


def write_nmea(rec: Recorded, path: Path) -> int:
    """The GNSS fixes of `rec` as RMC sentences at their arrival times; how many."""
    lines = []
    for t_s, key, payload in rec.inputs:
        if key != keys.OBU_GNSS:
            continue
        core = decode_frame(payload).core
        utc = rec.utc_epoch + timedelta(seconds=round(t_s, 2))
        knots = (core.speed_mps or 0.0) / KNOTS_MPS
        fields = [
            "GPRMC",
            utc.strftime("%H%M%S.") + f"{utc.microsecond // 10_000:02d}",
            "A",
            _ddmm(core.lat_deg, 2),
            "N" if core.lat_deg >= 0 else "S",
            _ddmm(core.lon_deg, 3),
            "E" if core.lon_deg >= 0 else "W",
            f"{knots:.3f}",
            f"{core.heading_deg or 0.0:.2f}",
            utc.strftime("%d%m%y"),
            "",
            "",
            "A",
        ]
        lines.append(_checksummed(",".join(fields)))
    path.write_text("\n".join(lines) + "\n")
    return len(lines)


def import_and_replay(capture: Path, nmea: Path, work: Path) -> list[WarningMessage]:
    """`rlrws-hil import` then `rlrws-hil replay` of the logs; the replayed decisions."""
    drive = work / "drive.mcap"
    argv = ["import", "--pcap", str(capture), "--nmea", str(nmea), "--utc-epoch", UTC_EPOCH]
    if rlrws_hil([*argv, "--out", str(drive)]) != 0:
        raise SystemExit("rlrws-hil import failed")
    if rlrws_hil(["replay", str(drive), "--out", str(work / "replay")]) != 0:
        raise SystemExit("rlrws-hil replay failed")
    lines = (work / "replay" / WARNINGS_JSONL).read_text().splitlines()
    return [WarningMessage.from_json(line) for line in lines]


def decision_rows(warnings: Sequence[WarningMessage]) -> list[dict[str, str]]:
    """The judged decisions as `expected_decisions.csv` holds them: time, status, colour,
    warning value u and advised acceleration (values to 1e-6), and the warner's reason."""
    return [
        {
            "t_s": f"{w.t_s:.3f}",
            "status": str(w.status),
            "color": w.color,
            "u": f"{w.value:.6f}",
            "advised_accel_mps2": f"{w.advised_accel_mps2:.6f}",
            "reason": w.reason,
        }
        for w in warnings
    ]


def decisions_csv(rows: Sequence[dict[str, str]]) -> str:
    out = io.StringIO()
    writer = csv.DictWriter(out, COLUMNS, lineterminator="\n")
    writer.writeheader()
    writer.writerows(rows)
    return out.getvalue()


def read_decisions(path: Path) -> list[dict[str, str]]:
    with path.open(newline="") as stream:
        return list(csv.DictReader(stream))


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument(
        "--expected-only",
        action="store_true",
        help="keep radio.pcap and gps.nmea; replay them and write expected_decisions.csv",
    )
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory(prefix="field-example-") as tmp:
        work = Path(tmp)
        if not args.expected_only:
            run = work / "run"
            if rlrws_hil(["run", str(SCENARIO), "--out", str(run), "--no-unaided"]) != 0:
                raise SystemExit("the rig run failed")
            rec = read_recording(run / RECORDING_FILE)
            if rec.utc_epoch != datetime.fromisoformat(UTC_EPOCH):
                raise SystemExit(f"the run's utc epoch {rec.utc_epoch} is not {UTC_EPOCH}")
            print(f"{write_capture(rec, CAPTURE)} V2X frames to {CAPTURE.name}")
            print(f"{write_nmea(rec, NMEA)} GNSS fixes to {NMEA.name}")
        rows = decision_rows(import_and_replay(CAPTURE, NMEA, work))
    EXPECTED.write_text(decisions_csv(rows))
    print(json.dumps({"decisions": len(rows), "written": EXPECTED.name}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
