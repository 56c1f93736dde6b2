"""Builds the compiled UPER codec in place (`python -m rlrws.j2735.fast.build`, run by
`make compiled`).

Incremental: nothing is done while the built module's fingerprint (schema, generator,
asn1tools' version) is current. A failed build (no C compiler, no Python headers) is reported
in one line and exits 0: the project then runs on asn1tools' reference codec.
"""

from __future__ import annotations

import sys
from pathlib import Path

import asn1tools

from rlrws.common import cython_build
from rlrws.j2735.fast.generate import fingerprint, generate

PACKAGE_DIR = Path(__file__).parent
BUILD_DIR = PACKAGE_DIR / cython_build.BUILD_DIR_NAME  # generated source and objects
MODULE = "rlrws.j2735.fast._uper"


def build() -> bool:
    """Build the module unless it is current; True if a current module is there after."""
    from rlrws.j2735.schema import SCHEMA_PATH, spec

    wanted = fingerprint(SCHEMA_PATH.read_bytes(), asn1tools.__version__)
    if cython_build.is_current(PACKAGE_DIR, "_uper", BUILD_DIR, wanted):
        return True
    print("building the compiled J2735 codec (rlrws.j2735.fast: seconds, once)", flush=True)
    source = generate(spec().types, wanted)
    cython_build.build_in_place(MODULE, "_uper.pyx", source, BUILD_DIR, wanted)
    return True


def main() -> int:
    return cython_build.build_command(
        build, "compiled J2735 codec not built", "J2735 runs on asn1tools' reference codec"
    )


if __name__ == "__main__":
    sys.exit(main())
