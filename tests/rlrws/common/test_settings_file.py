"""Numbers that are numbers in every model read from a file (`StrictNumbers`)."""

from __future__ import annotations

import ast
from datetime import datetime
from pathlib import Path

import pytest
from pydantic import ConfigDict, ValidationError

from rlrws.common.settings_file import StrictNumbers

ROOT = Path(__file__).resolve().parents[3]
PACKAGES = ("rlrws", "rsu_sim", "obu_sim", "hil")


class Example(StrictNumbers):
    model_config = ConfigDict(frozen=True, extra="forbid")

    limit: float | bool
    count: int | None = None
    points_s: tuple[float, ...] = ()
    name: str = "x"
    folder: Path = Path(".")
    at: datetime | None = None


@pytest.mark.parametrize(
    ("data", "field"),
    [
        ({"limit": "1.25"}, "limit"),
        ({"limit": 1.0, "count": "3"}, "count"),
        ({"limit": 1.0, "points_s": [1.0, "2"]}, "points_s"),
    ],
)
def test_a_quoted_number_is_refused_naming_its_field(data: dict[str, object], field: str) -> None:
    with pytest.raises(ValidationError, match=rf"{field}\n.*not the string"):
        Example.model_validate(data)


def test_numbers_and_the_strings_of_other_types_are_read_as_before() -> None:
    model = Example.model_validate(
        {"limit": 1, "count": 3, "points_s": [1, 2.5], "name": "7", "folder": "a/b",
         "at": "2026-06-01T12:00:00Z"}
    )  # fmt: skip
    assert model.limit == 1.0 and model.points_s == (1.0, 2.5) and model.name == "7"
    assert model.folder == Path("a/b") and model.at is not None


def test_every_model_of_the_packages_derives_strict_numbers() -> None:
    """A new model that derives pydantic's BaseModel itself would read quoted numbers."""
    plain = []
    for package in PACKAGES:
        for path in (ROOT / package).rglob("*.py"):
            for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
                if isinstance(node, ast.ClassDef) and any(
                    isinstance(b, ast.Name) and b.id == "BaseModel" for b in node.bases
                ):
                    plain.append(f"{path.relative_to(ROOT)}:{node.name}")
    assert plain == ["rlrws/common/settings_file.py:StrictNumbers"]
