"""The shared --config command line: a bad file or key is named, exit code 2, no traceback."""

from __future__ import annotations

from pathlib import Path

import pytest
from pydantic import BaseModel, ConfigDict, Field

from rlrws.bus.process import settings_from_argv


class Inner(BaseModel):
    model_config = ConfigDict(extra="forbid")
    latency_s: float = Field(0.15, ge=0)


class Demo(BaseModel):
    model_config = ConfigDict(extra="forbid")
    name: str
    link: Inner = Inner()


def run(tmp_path: Path, text: str) -> Demo:
    path = tmp_path / "c.toml"
    path.write_text(text)
    return settings_from_argv(["--config", str(path)], Demo, "demo", "a demo")


def test_loads_a_good_file(tmp_path: Path) -> None:
    s = run(tmp_path, 'name = "x"\n[link]\nlatency_s = 0.2\n')
    assert s == Demo(name="x", link=Inner(latency_s=0.2))


@pytest.mark.parametrize(
    ("text", "needle"),
    [
        ('name = "x"\nlink.latncy_s = 1\n', "link.latncy_s"),
        ('name = "x"\nlink.latency_s = -1\n', "link.latency_s"),
        ("link.latency_s = 1\n", "name"),
        ("name = \n", "not valid .toml"),
    ],
)
def test_errors_exit_2_naming_the_problem(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], text: str, needle: str
) -> None:
    with pytest.raises(SystemExit) as exc:
        run(tmp_path, text)
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert err.startswith("demo: ") and needle in err and "Traceback" not in err


def test_missing_file_is_named(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        settings_from_argv(["--config", str(tmp_path / "nope.toml")], Demo, "demo", "a demo")
    assert exc.value.code == 2 and "nope.toml" in capsys.readouterr().err
