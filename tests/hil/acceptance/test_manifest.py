"""An acceptance folder's manifest (`hil.acceptance.manifest`) and `rlrws-hil accept --verify`,
on folders made by hand: what `sha256sum -c` misses (files added after the run) is named, as
is every file changed or gone, one line each."""

from __future__ import annotations

import io
import re
import shutil
import subprocess
from pathlib import Path

import pytest
from rich.console import Console

from hil.acceptance.manifest import (
    MANIFEST,
    EvidenceFolderError,
    check_folder,
    write_manifest,
)
from hil.cli.main import main

ODD_NAME = "odd\\name\nwith a newline.txt"
"""A name `sha256sum` escapes: a backslash and a newline."""


def _evidence(folder: Path) -> Path:
    """A folder shaped as `accept` leaves it: reports, run folders with their locks."""
    run = folder / "evidence" / "runs" / "single-red-lockstep"
    run.mkdir(parents=True)
    (run / "metrics.json").write_text('{"collision": false}\n')
    (run / "recording.mcap").write_bytes(bytes(range(256)) * 64)
    (run / "run.lock").write_text("4242\n")
    (folder / "evidence" / "replays").mkdir()
    (folder / "report.json").write_text("{}\n")
    (folder / "run.lock").write_text("4243\n")
    (folder / ODD_NAME).write_text("odd\n")
    write_manifest(folder)
    return folder


def _sha256sum_ok(folder: Path) -> bool | None:
    """`sha256sum -c` of the folder's manifest (None: coreutils are not installed)."""
    tool = shutil.which("sha256sum")
    if tool is None:
        return None
    done = subprocess.run([tool, "-c", "--quiet", MANIFEST], cwd=folder, capture_output=True)
    return done.returncode == 0


def _verify(*argv: str) -> tuple[int, list[str]]:
    buf = io.StringIO()
    code = main(["accept", "--verify", *argv], console=Console(file=buf, width=80))
    return code, buf.getvalue().splitlines()


def test_a_fresh_folder_matches_its_manifest_which_lists_every_file(tmp_path: Path) -> None:
    folder = _evidence(tmp_path / "acc")
    check = check_folder(folder)
    assert check.problems == [] and check.files == 6
    lines = (folder / MANIFEST).read_text().splitlines()
    assert [line.partition("  ")[2] for line in lines] == [
        "evidence/runs/single-red-lockstep/metrics.json",
        "evidence/runs/single-red-lockstep/recording.mcap",
        "evidence/runs/single-red-lockstep/run.lock",
        "odd\\\\name\\nwith a newline.txt",
        "report.json",
        "run.lock",
    ]
    assert lines[3].startswith("\\")
    assert _sha256sum_ok(folder) in (True, None)  # coreutils read the format, escapes too
    code, out = _verify(str(folder))
    assert code == 0 and len(out) == 1
    assert "all 6 files match manifest.sha256" in out[0] and "not signed" in out[0]


def test_files_planted_after_the_run_are_named_though_sha256sum_passes(tmp_path: Path) -> None:
    folder = _evidence(tmp_path / "acc")
    (folder / "evidence" / "runs" / "planted-lockstep").mkdir()
    (folder / "evidence" / "runs" / "planted-lockstep" / "metrics.json").write_text("{}")
    (folder / "evidence" / "replays" / "run.lock").write_text("1\n")
    (folder / "extra.html").write_text("<p>PASSED</p>")
    (folder / "link").symlink_to(tmp_path)
    assert _sha256sum_ok(folder) in (True, None)  # the finding: the listed files still match
    expected = [
        "not in the manifest: evidence/replays/run.lock",
        "not in the manifest: evidence/runs/planted-lockstep/metrics.json",
        "not in the manifest: extra.html",
        "not in the manifest: link",
    ]
    assert check_folder(folder).problems == expected
    assert _verify(str(folder)) == (1, expected)


def test_a_changed_a_missing_and_a_replaced_file_are_each_named(tmp_path: Path) -> None:
    folder = _evidence(tmp_path / "acc")
    run = folder / "evidence" / "runs" / "single-red-lockstep"
    (run / "metrics.json").write_text('{"collision": true}\n')
    (run / "recording.mcap").unlink()
    (folder / "report.json").unlink()
    (folder / "report.json").symlink_to(run / "run.lock")
    (folder / ODD_NAME).write_text("changed\n")
    expected = [
        "changed: evidence/runs/single-red-lockstep/metrics.json",
        "missing: evidence/runs/single-red-lockstep/recording.mcap",
        "changed: odd\\\\name\\nwith a newline.txt",
        "not a regular file: report.json",
    ]
    assert check_folder(folder).problems == expected
    assert _verify(str(folder)) == (1, expected)


def test_a_manifest_naming_paths_outside_the_folder_or_garbage_is_refused_line_by_line(
    tmp_path: Path,
) -> None:
    folder = _evidence(tmp_path / "acc")
    digest = "0" * 64
    with (folder / MANIFEST).open("a") as manifest:
        manifest.write(f"{digest}  ../outside.txt\n")
        manifest.write(f"{digest}  /etc/passwd\n")
        manifest.write(f"{digest}  ./report.json\n")
        manifest.write("not a line of sha256sum\n")
        manifest.write(f"{digest}  report.json\n")
    assert check_folder(folder).problems == [
        "manifest line 7: not a plain path inside the folder: ../outside.txt",
        "manifest line 8: not a plain path inside the folder: /etc/passwd",
        "manifest line 9: not a plain path inside the folder: ./report.json",
        "manifest line 10: not '<sha256>  <file>'",
        "manifest line 11: report.json listed twice",
    ]
    (folder / MANIFEST).write_bytes(b"\xff\xfe")
    assert check_folder(folder).problems == ["manifest.sha256: not UTF-8 text"]


@pytest.mark.parametrize(
    ("make", "message"),
    [
        (lambda p: None, "no such folder"),
        (lambda p: p.write_text("x"), "not a folder"),
        (lambda p: p.mkdir(), "no manifest.sha256 (not an acceptance folder"),
    ],
)
def test_a_folder_that_is_no_report_exits_2_in_one_line(
    tmp_path: Path, make: object, message: str, capsys: pytest.CaptureFixture[str]
) -> None:
    folder = tmp_path / "acc"
    make(folder)  # type: ignore[operator]
    with pytest.raises(EvidenceFolderError, match=re.escape(message)):
        check_folder(folder)
    assert _verify(str(folder)) == (2, [])
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and message in err


@pytest.mark.parametrize(
    "extra",
    [["single-red"], ["--out", "x"], ["--force"], ["--warner", "rlrws"], ["--sign", "k.pem"]],
)
def test_verify_takes_no_run_options(
    tmp_path: Path, extra: list[str], capsys: pytest.CaptureFixture[str]
) -> None:
    folder = _evidence(tmp_path / "acc")
    assert _verify(str(folder), *extra) == (2, [])
    assert "--verify DIR checks a report folder; it takes no" in capsys.readouterr().err
