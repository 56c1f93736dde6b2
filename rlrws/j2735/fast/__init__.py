"""The compiled UPER codec: generated Cython functions for the rig's messages, asn1tools
kept as the reference and fallback (`rlrws.j2735.fast.generate` says what it covers).

`python -m rlrws.j2735.fast.build` (run by `make compiled`) builds `_uper` in place. Where it
is not built, out of date (the schema or the generator changed since) or switched off with
RLRWS_J2735_CODEC=reference, `codec()` is None, says so once, and everything runs on
asn1tools.
"""

from __future__ import annotations

import functools
import importlib
import logging
import os
from pathlib import Path
from types import ModuleType

import asn1tools

from rlrws.j2735.fast.generate import fingerprint

#: The environment variable that chooses the codec: "reference" forces asn1tools; anything
#: else (or unset) uses the compiled codec where it is built.
CODEC_ENV = "RLRWS_J2735_CODEC"

log = logging.getLogger(__name__)


@functools.cache
def codec(schema_path: Path) -> ModuleType | None:
    """The built module if it is current for the schema at `schema_path`, else None."""
    if os.environ.get(CODEC_ENV) == "reference":
        return None
    try:
        module = importlib.import_module("rlrws.j2735.fast._uper")
    except ImportError:
        log.warning("the compiled J2735 codec is not built (make compiled): using asn1tools")
        return None
    if fingerprint(schema_path.read_bytes(), asn1tools.__version__) != module.FINGERPRINT:
        log.warning("the compiled J2735 codec is out of date (make compiled): using asn1tools")
        return None
    return module
