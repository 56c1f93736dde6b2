"""The rlrws-j2735 CLI: decode to canonical JSON, encode canonical JSON back to UPER hex."""

from __future__ import annotations

import json
from datetime import UTC, datetime
from pathlib import Path

import pytest

from rlrws.j2735.canonical import to_canonical
from rlrws.j2735.cli import main
from rlrws.j2735.codec import encode_frame
from rlrws.j2735.examples import rig_bsm, rig_spat
from rlrws.j2735.frame import decode_raw
from rlrws.j2735.schema import spec

SPAT_BYTES = encode_frame(rig_spat(datetime(2026, 12, 14, 21, 30, tzinfo=UTC)))


def test_decode_hex_prints_canonical_json(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["decode", "--hex", SPAT_BYTES.hex()]) == 0
    printed = json.loads(capsys.readouterr().out)
    assert printed == to_canonical(decode_raw(SPAT_BYTES))
    assert printed["messageId"] == 19 and "SPAT" in printed["value"]


def test_decode_files_hex_and_binary(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    hex_file = tmp_path / "spat.hex"
    hex_file.write_text(SPAT_BYTES.hex() + "\n")
    bin_file = tmp_path / "bsm.uper"
    bin_file.write_bytes(encode_frame(rig_bsm()))
    assert main(["decode", str(hex_file), str(bin_file)]) == 0
    out = capsys.readouterr().out
    decoder = json.JSONDecoder()
    first, end = decoder.raw_decode(out)
    second, _ = decoder.raw_decode(out[end:].lstrip())
    assert (first["messageId"], second["messageId"]) == (19, 20)


def test_encode_gives_back_the_frame(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "spat.json"
    path.write_text(json.dumps(to_canonical(decode_raw(SPAT_BYTES))))
    assert main(["encode", str(path)]) == 0
    assert capsys.readouterr().out.strip() == SPAT_BYTES.hex()


def test_unsupported_and_corrupt_frames_exit_1(capsys: pytest.CaptureFixture[str]) -> None:
    tim = bytes(spec().encode("MessageFrame", {"messageId": 31, "value": b"\x00"}))
    assert main(["decode", "--hex", tim.hex()]) == 1
    assert "TravelerInformation" in capsys.readouterr().err
    assert main(["decode", "--hex", SPAT_BYTES[:5].hex()]) == 1
    assert "SPAT" in capsys.readouterr().err


def test_bad_usage_exits_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["decode", str(tmp_path / "missing.hex")]) == 2
    assert "cannot read" in capsys.readouterr().err
    assert main(["decode", "--hex", "zz"]) == 2
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    assert main(["encode", str(bad)]) == 2
    assert "not JSON" in capsys.readouterr().err


def test_encode_of_invalid_json_names_the_field(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    obj = to_canonical(decode_raw(SPAT_BYTES))
    obj["value"]["SPAT"]["intersections"][0]["revision"] = 500
    path = tmp_path / "spat.json"
    path.write_text(json.dumps(obj))
    assert main(["encode", str(path)]) == 1
    assert "revision" in capsys.readouterr().err
