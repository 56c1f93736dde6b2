"""Builds the warner's kernels (`rlrws/prediction/kernels.py`) as the extension
`rlrws.prediction._kernels` in place (`python -m rlrws.prediction.kernels_build`, run by
`make compiled`).

Incremental: nothing is done while the built module's stamp (the source's digest, Cython's
version) is current. A failed build (no C compiler, no Python headers) is reported in one
line and exits 0: the warner then runs the kernels as Python (`rlrws.prediction.compiled`).
"""

from __future__ import annotations

import sys
from pathlib import Path

from rlrws.common import cython_build
from rlrws.prediction.compiled import COMPILED_MODULE, SOURCE_PATH, source_digest

PACKAGE_DIR = Path(__file__).parent
BUILD_DIR = PACKAGE_DIR / cython_build.BUILD_DIR_NAME  # the source copy, C and objects


def build() -> None:
    """Build the module unless it is current."""
    import Cython

    digest = source_digest()
    wanted = f"{digest} cython-{Cython.__version__}"
    if cython_build.is_current(PACKAGE_DIR, "_kernels", BUILD_DIR, wanted):
        return
    print("building the warner's kernels (rlrws.prediction._kernels: seconds, once)", flush=True)
    source = f"{SOURCE_PATH.read_text()}\n\nSOURCE_DIGEST = {digest!r}\n"
    cython_build.build_in_place(COMPILED_MODULE, "_kernels.py", source, BUILD_DIR, wanted)


def main() -> int:
    return cython_build.build_command(
        build, "the warner's kernels are not compiled", "they run as Python"
    )


if __name__ == "__main__":
    sys.exit(main())
