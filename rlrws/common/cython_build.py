"""Building a Cython module in place, as `make compiled` does for the compiled J2735 codec
(`rlrws.j2735.fast.build`) and the warner's kernels (`rlrws.prediction.kernels_build`).

Both are incremental on a fingerprint of what the module is built from: `build_in_place`
does nothing while the built module and its stamp are there and the stamp holds the wanted
fingerprint. The module is built beside its package's sources (setuptools' `build_ext` with
`build_lib` at the directory that holds the top package), its generated C and objects in the
build directory, which git ignores.
"""

from __future__ import annotations

import sys
import sysconfig
from collections.abc import Callable
from pathlib import Path

BUILD_DIR_NAME = "_build"
"""The folder of a package where its build keeps the generated source, C and objects."""
COMPILE_ARGS = ("-O2", "-g0", "-ffp-contract=off")
"""No fused multiply-add, whatever the compiler's default for the machine: a module's floats
are then those of its Python source and of NumPy, operation by operation. No debug
information (Python's own flags ask for `-g`): it changes no instruction and is most of the
build's time, the codec's 14 s against 8 s."""


def built_path(package_dir: Path, name: str) -> Path:
    """Where the extension module `name` of the package at `package_dir` lies once built."""
    return package_dir / f"{name}{sysconfig.get_config_var('EXT_SUFFIX')}"


def is_current(package_dir: Path, name: str, build_dir: Path, fingerprint: str) -> bool:
    """Whether the module is built and its stamp says `fingerprint`."""
    stamp = build_dir / "fingerprint"
    return built_path(package_dir, name).exists() and (
        stamp.exists() and stamp.read_text() == fingerprint
    )


def build_in_place(
    module: str, source_name: str, source_text: str, build_dir: Path, fingerprint: str
) -> None:
    """Write `source_text` as `build_dir/source_name` (a .pyx, or a .py in Cython's
    pure-Python mode), compile it into the extension `module` (dotted) next to its package's
    sources and stamp it with `fingerprint`. Raises what Cython or the compiler raise (no
    compiler, no Python headers)."""
    from Cython.Build import cythonize
    from setuptools import Distribution, Extension

    build_dir.mkdir(exist_ok=True)
    source = build_dir / source_name
    source.write_text(source_text)
    extension = Extension(module, [str(source)], extra_compile_args=list(COMPILE_ARGS))
    modules = cythonize([extension], build_dir=str(build_dir), quiet=True)
    dist = Distribution({"name": module.replace(".", "-"), "ext_modules": modules})
    command = dist.get_command_obj("build_ext")
    top_package_parent = Path(__file__).resolve().parents[2]  # the directory that holds rlrws/
    command.build_lib = str(top_package_parent)
    command.build_temp = str(build_dir / "objects")
    command.ensure_finalized()
    command.run()
    (build_dir / "fingerprint").write_text(fingerprint)


def build_command(build: Callable[[], object], not_built: str, instead: str) -> int:
    """A build's command line: run `build`; where it fails (no compiler, no Python headers),
    say in one line what is not built (`not_built`), why, and what runs `instead`, and exit
    0 all the same: the project works without the module."""
    try:
        build()
    except Exception as exc:  # noqa: BLE001 - any failure leaves the Python fallback in place
        print(f"{not_built} ({type(exc).__name__}: {exc}); {instead}", file=sys.stderr)
    return 0
