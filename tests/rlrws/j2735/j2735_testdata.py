"""Access to the shared interop vectors (../shared/interop/j2735 beside the repository).

The vectors are not part of the project: tests that use them skip, saying why, where the
directory does not exist.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest

REPO_ROOT = Path(__file__).resolve().parents[3]
INTEROP_DIR = REPO_ROOT.parent / "shared" / "interop" / "j2735"
OPEN_TYPE_MEMBERS = ("partII-Value", "regExtValue")

needs_interop = pytest.mark.skipif(
    not (INTEROP_DIR / "frames.tsv").is_file(),
    reason=f"interop vectors not found at {INTEROP_DIR} (they live in ../shared, beside the repo)",
)


def frame_table() -> dict[str, int]:
    """Sample name -> frame_bytes (the MessageFrame's own length, trailer excluded)."""
    path = INTEROP_DIR / "frames.tsv"
    if not path.is_file():
        return {}
    rows = path.read_text().splitlines()[1:]
    return {name: int(frame) for name, _, frame in (row.split("\t") for row in rows if row)}


def sample_bytes(name: str) -> bytes:
    return bytes.fromhex((INTEROP_DIR / "samples" / f"{name}.hex").read_text().strip())


def expected_json(name: str) -> dict[str, Any]:
    return json.loads((INTEROP_DIR / "expected" / f"{name}.json").read_text())


def mask_open_types(obj: Any) -> Any:
    """Open types reduced to their type name: what is compared when one side is undecoded."""
    if isinstance(obj, dict):
        return {
            k: sorted(v) if k in OPEN_TYPE_MEMBERS else mask_open_types(v) for k, v in obj.items()
        }
    if isinstance(obj, list):
        return [mask_open_types(v) for v in obj]
    return obj


def graft_open_types(expected: Any, decoded: Any) -> Any:
    """`expected` with each open type's value replaced by the decoder's (undecoded) one."""
    if isinstance(expected, dict):
        return {
            k: decoded[k] if k in OPEN_TYPE_MEMBERS else graft_open_types(v, decoded[k])
            for k, v in expected.items()
        }
    if isinstance(expected, list):
        return [graft_open_types(e, d) for e, d in zip(expected, decoded, strict=True)]
    return expected
