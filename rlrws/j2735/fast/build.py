"""Builds the compiled UPER codec in place (`python -m rlrws.j2735.fast.build`, run by
`make compiled`).

Incremental: nothing is done while the built module's fingerprint (schema, generator,
asn1tools' version) is current. A failed build (no C compiler, no Python headers) is reported
in one line and exits 0: the project then runs on asn1tools' reference codec.
"""

from __future__ import annotations

import sys
import sysconfig
from pathlib import Path

import asn1tools

from rlrws.j2735.fast.generate import fingerprint, generate

PACKAGE_DIR = Path(__file__).parent
BUILD_DIR = PACKAGE_DIR / "_build"  # generated source and objects (not in git)
MODULE = "rlrws.j2735.fast._uper"


def built_path() -> Path:
    """Where the built extension module lies."""
    return PACKAGE_DIR / f"_uper{sysconfig.get_config_var('EXT_SUFFIX')}"


def build() -> bool:
    """Build the module unless it is current; True if a current module is there after."""
    from rlrws.j2735.schema import SCHEMA_PATH, spec

    wanted = fingerprint(SCHEMA_PATH.read_bytes(), asn1tools.__version__)
    stamp = BUILD_DIR / "fingerprint"
    if built_path().exists() and stamp.exists() and stamp.read_text() == wanted:
        return True
    print("building the compiled J2735 codec (rlrws.j2735.fast: about a minute, once)", flush=True)
    BUILD_DIR.mkdir(exist_ok=True)
    source = BUILD_DIR / "_uper.pyx"
    source.write_text(generate(spec().types, wanted))
    _compile(source)
    stamp.write_text(wanted)
    return True


def _compile(source: Path) -> None:
    from Cython.Build import cythonize
    from setuptools import Distribution, Extension

    extension = Extension(MODULE, [str(source)], extra_compile_args=["-O2"])
    modules = cythonize([extension], build_dir=str(BUILD_DIR), quiet=True)
    dist = Distribution({"name": "rlrws-j2735-fast", "ext_modules": modules})
    command = dist.get_command_obj("build_ext")
    command.build_lib = str(PACKAGE_DIR.parents[2])  # the directory that holds rlrws/
    command.build_temp = str(BUILD_DIR / "objects")
    command.ensure_finalized()
    command.run()


def main() -> int:
    try:
        build()
    except Exception as exc:  # no compiler, no headers, no Cython: the reference codec runs
        print(
            f"compiled J2735 codec not built ({type(exc).__name__}: {exc}); "
            "J2735 runs on asn1tools' reference codec",
            file=sys.stderr,
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
