"""The in-place builds' bookkeeping: a build is current only with its module and its stamp,
and a build that fails says so in one line and leaves the Python fallback in place."""

from __future__ import annotations

from pathlib import Path

import pytest

from rlrws.common import cython_build


def test_a_module_is_current_only_with_its_stamp(tmp_path: Path) -> None:
    build_dir = tmp_path / "_build"
    assert not cython_build.is_current(tmp_path, "_mod", build_dir, "abc")
    cython_build.built_path(tmp_path, "_mod").write_bytes(b"")
    assert not cython_build.is_current(tmp_path, "_mod", build_dir, "abc")  # no stamp
    build_dir.mkdir()
    (build_dir / "fingerprint").write_text("abc")
    assert cython_build.is_current(tmp_path, "_mod", build_dir, "abc")
    assert not cython_build.is_current(tmp_path, "_mod", build_dir, "another source")


def test_a_failed_build_says_what_runs_instead_and_exits_0(
    capsys: pytest.CaptureFixture[str],
) -> None:
    def no_compiler() -> None:
        raise OSError("gcc: not found")

    assert cython_build.build_command(no_compiler, "the thing is not built", "Python runs") == 0
    err = capsys.readouterr().err
    assert err == "the thing is not built (OSError: gcc: not found); Python runs\n"
