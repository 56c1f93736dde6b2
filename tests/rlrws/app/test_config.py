"""The shared --config loader: a bad file or key is named, exit code 2, no traceback."""

from __future__ import annotations

from pathlib import Path

import pytest
from pydantic import BaseModel, ConfigDict, Field

from rlrws.app.config import ConfigError, load_settings, settings_from_argv


class Inner(BaseModel):
    model_config = ConfigDict(extra="forbid")
    latency_s: float = Field(0.15, ge=0)


class Demo(BaseModel):
    model_config = ConfigDict(extra="forbid")
    name: str
    link: Inner = Inner()


def write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "c.toml"
    path.write_text(text)
    return path


def test_loads_a_good_file(tmp_path: Path) -> None:
    s = load_settings(write(tmp_path, 'name = "x"\n[link]\nlatency_s = 0.2\n'), Demo)
    assert s == Demo(name="x", link=Inner(latency_s=0.2))


@pytest.mark.parametrize(
    ("text", "needle"),
    [
        ('name = "x"\nlink.latncy_s = 1\n', "link.latncy_s"),
        ('name = "x"\nlink.latency_s = -1\n', "link.latency_s"),
        ("link.latency_s = 1\n", "name"),
        ("name = \n", "not valid TOML"),
    ],
)
def test_errors_name_the_problem(tmp_path: Path, text: str, needle: str) -> None:
    with pytest.raises(ConfigError, match=needle):
        load_settings(write(tmp_path, text), Demo)


def test_missing_file_is_named(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="nope.toml"):
        load_settings(tmp_path / "nope.toml", Demo)


def test_argv_error_exits_2_with_a_message(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = write(tmp_path, 'name = "x"\nbogus = 1\n')
    with pytest.raises(SystemExit) as exc:
        settings_from_argv(["--config", str(path)], Demo, "demo", "a demo")
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert "demo:" in err and "bogus" in err and "Traceback" not in err
