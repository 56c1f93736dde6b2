"""Which build of the warner's kernels (`rlrws.prediction.kernels`) runs.

`python -m rlrws.prediction.kernels_build` (run by `make compiled`) compiles `kernels.py` into
the extension `rlrws.prediction._kernels`, which carries the digest of the source it was
built from (`SOURCE_DIGEST`). `kernels()` is that module where it is built and current; where
it is not built, out of date (`kernels.py` changed since) or switched off with RLRWS_KERNELS=python,
it is `kernels.py` run as Python, which gives the same floats about 300 times slower (a 10 s
look-ahead in about 20 ms, against 60 us), and says so once.
"""

from __future__ import annotations

import functools
import hashlib
import importlib
import logging
import os
from pathlib import Path
from types import ModuleType

#: The environment variable that chooses the kernels: "python" runs `kernels.py` as Python;
#: anything else (or unset) the compiled module where it is built.
KERNELS_ENV = "RLRWS_KERNELS"
SOURCE_PATH = Path(__file__).with_name("kernels.py")
COMPILED_MODULE = "rlrws.prediction._kernels"

log = logging.getLogger(__name__)


def source_digest() -> str:
    """The digest of `kernels.py` a current compiled module carries. The build's stamp adds
    Cython's version (`kernels_build`); a process checks the source only, without importing
    Cython (5-7 ms of a cold warner's start)."""
    return hashlib.sha256(SOURCE_PATH.read_bytes()).hexdigest()


@functools.cache
def kernels() -> ModuleType:
    """The compiled kernels if built and current, else `rlrws.prediction.kernels` as Python."""
    python = "rlrws.prediction.kernels"
    if os.environ.get(KERNELS_ENV) == "python":
        return importlib.import_module(python)
    try:
        module = importlib.import_module(COMPILED_MODULE)
    except ImportError:
        log.warning("the warner's kernels are not compiled (make compiled): running them as Python")
        return importlib.import_module(python)
    if source_digest() != module.SOURCE_DIGEST:
        log.warning("the warner's compiled kernels are out of date (make compiled): running Python")
        return importlib.import_module(python)
    return module
