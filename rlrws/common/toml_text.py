"""TOML text parsed with every failure a `tomllib.TOMLDecodeError`, the one error a loader of
a user's file catches: `tomllib` recurses once per nested table or array, so a file nested a
few thousand levels deep (a line of `[[[[...`) ends in a RecursionError of the parser, which
is refused here as a decode error saying so."""

from __future__ import annotations

import tomllib
from typing import Any


def loads_toml(text: str) -> dict[str, Any]:
    """`tomllib.loads(text)`; TOMLDecodeError also for nesting deeper than the parser goes."""
    try:
        return tomllib.loads(text)
    except RecursionError:
        raise tomllib.TOMLDecodeError(
            "tables or arrays nested deeper than the parser goes (Python's recursion limit)"
        ) from None
