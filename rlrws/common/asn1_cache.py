"""Parsed ASN.1 modules, kept on disk so that a process does not parse them at every start.

Parsing (pyparsing) is 0.2 to 0.9 s of a process's start-up, compiling the parsed form a few
ms. The cache is keyed by the modules' text and the asn1tools and Python versions and holds
plain data (marshal); an unreadable or corrupt entry is parsed anew and an unwritable cache
only costs the parse.
"""

from __future__ import annotations

import contextlib
import hashlib
import marshal
import os
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import asn1tools


def cache_dir() -> Path:
    """Where parsed schemas are kept: $RLRWS_CACHE_DIR, else the user's cache directory."""
    if env := os.environ.get("RLRWS_CACHE_DIR"):
        return Path(env)
    return Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "rlrws"


def parsed_modules(name: str, paths: Sequence[Path]) -> dict[str, Any]:
    """What `asn1tools.parse_files(paths)` returns, from the cache entry `name-<hash>` when
    these exact texts were parsed before."""
    texts = [p.read_bytes() for p in paths]
    tag = f"{asn1tools.__version__} {sys.version}".encode()
    digest = hashlib.sha256(b"\0".join([*texts, tag])).hexdigest()[:20]
    path = cache_dir() / f"{name}-{digest}.marshal"
    try:
        parsed = marshal.loads(path.read_bytes())
        if isinstance(parsed, dict):
            return parsed
    except (OSError, ValueError, EOFError, TypeError):
        pass
    # the 1609.2 modules carry a few cp1252 quotes in comments: those are replaced
    parsed = asn1tools.parse_string("\n".join(t.decode(errors="replace") for t in texts))
    with contextlib.suppress(OSError):
        path.parent.mkdir(parents=True, exist_ok=True)
        part = path.with_name(f"{path.name}.{os.getpid()}.part")
        part.write_bytes(marshal.dumps(parsed))
        part.replace(path)  # atomic: a concurrent reader sees all of it or nothing
    return parsed
