"""Import every module of the project once, so that Python writes the bytecode of each and
of everything they import (`make compiled`).

The dependencies install without byte-compiling (uv's default, pip's `--no-compile`): most
of the 2 GB they unpack is never imported, and compiling it all is most of an install's time.
What the project imports is compiled here, once, so that a run's five processes do not each
compile the same modules on their first start, and so that they start as fast where
PYTHONDONTWRITEBYTECODE is set for them. A module a function imports later is compiled the
first time one does (where bytecode is written: the Makefile writes it for its commands).
"""

from __future__ import annotations

import importlib
import pkgutil
import sys

PACKAGES = ("rlrws", "hil", "rsu_sim", "obu_sim")


def main() -> int:
    names = [
        info.name
        for package in PACKAGES
        for info in pkgutil.walk_packages(importlib.import_module(package).__path__, package + ".")
        if not info.name.endswith(".__main__")
    ]
    for name in names:
        importlib.import_module(name)
    print(f"compile_imports: {len(names)} modules of the project, {len(sys.modules)} in all")
    return 0


if __name__ == "__main__":
    sys.exit(main())
