"""`rlrws-hil run --display`: the run gets a display port and the URL is printed."""

from __future__ import annotations

import io
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest
from rich.console import Console

from hil.cli import main as cli


@dataclass
class _Result:
    ok: bool
    error: str | None
    metrics: dict[str, Any]
    out_dir: Path


class _Run:
    """Records the rig's keywords (the rig itself is tested with the rig)."""

    def __init__(self) -> None:
        self.calls: list[dict[str, Any]] = []

    def __call__(self, _scenario: Any, **kwargs: Any) -> _Result:
        self.calls.append(kwargs)
        return _Result(
            True, None, {"acceptance": {"passed": True, "checks": []}}, kwargs["out_dir"]
        )


def _run(argv: list[str]) -> tuple[_Run, str]:
    fake, buf = _Run(), io.StringIO()
    assert cli.main(argv, run_fn=fake, console=Console(file=buf, width=200)) == 0
    return fake, buf.getvalue()


def test_display_gives_the_run_a_port_and_prints_its_url(tmp_path: Path) -> None:
    argv = ["run", "single-red", "--out", str(tmp_path)]
    fake, out = _run(argv)
    assert "display_port" not in fake.calls[0] and "driver view" not in out
    fake, out = _run([*argv, "--display", "8123"])
    assert fake.calls[0]["display_port"] == 8123
    assert "http://127.0.0.1:8123/" in out
    assert f"rlrws-display --replay {tmp_path / 'recording.mcap'}" in out.replace("\n", "")
    fake, out = _run([*argv, "--display"])  # a free port
    port = fake.calls[0]["display_port"]
    assert 1 <= port <= 65535 and f"http://127.0.0.1:{port}/" in out


@pytest.mark.parametrize("port", ["0", "70000", "http"])
def test_display_refuses_a_bad_port(tmp_path: Path, port: str) -> None:
    with pytest.raises(SystemExit) as exc:
        cli.main(["run", "single-red", "--out", str(tmp_path), "--display", port], run_fn=_Run())
    assert exc.value.code == 2
