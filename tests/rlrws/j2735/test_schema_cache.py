"""The parsed-schema cache: same specification as a fresh parse, robust to a bad cache."""

from __future__ import annotations

from pathlib import Path

import asn1tools
import pytest

from rlrws.j2735 import schema


def _entries(root: Path) -> list[Path]:
    return sorted(root.glob("j2735-*.marshal"))


def test_cache_is_written_once_and_gives_the_fresh_parse(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("RLRWS_CACHE_DIR", str(tmp_path))
    fresh = asn1tools.parse_files(str(schema.SCHEMA_PATH))
    assert schema._parsed_module() == fresh  # parsed, then written
    (entry,) = _entries(tmp_path)
    stamp = entry.stat().st_mtime_ns
    assert schema._parsed_module() == fresh  # read back
    assert entry.stat().st_mtime_ns == stamp
    spec = asn1tools.compile_dict(schema._parsed_module(), "uper")
    reference = asn1tools.compile_files(str(schema.SCHEMA_PATH), "uper")
    assert sorted(spec.types) == sorted(reference.types)


def test_corrupt_cache_entry_is_parsed_anew_and_replaced(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("RLRWS_CACHE_DIR", str(tmp_path))
    schema._parsed_module()
    (entry,) = _entries(tmp_path)
    entry.write_bytes(b"\x00garbage")
    assert schema._parsed_module() == asn1tools.parse_files(str(schema.SCHEMA_PATH))
    assert entry.read_bytes() != b"\x00garbage"


def test_unwritable_cache_only_costs_the_parse(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("a file where the cache directory should be")
    monkeypatch.setenv("RLRWS_CACHE_DIR", str(blocker / "cache"))
    assert schema._parsed_module() == asn1tools.parse_files(str(schema.SCHEMA_PATH))
