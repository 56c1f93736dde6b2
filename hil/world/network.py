"""Build the SUMO network from the plain files in this folder with netconvert.

The build is cached: the output lives under `out_dir/<hash of the inputs and options>/`, so a
second run (or a parallel campaign) reuses it instead of calling netconvert again. The
generated-on comment netconvert writes (a timestamp and absolute paths) is stripped, so the
same inputs always give byte-identical output.
"""

from __future__ import annotations

import hashlib
import os
import re
import subprocess
import tempfile
from pathlib import Path

import sumo
import sumolib

from hil.world.reference import NETWORK_ID

WORLD_DIR = Path(__file__).resolve().parent
STEM = "csah18_csah21"
INPUTS: dict[str, str] = {
    "--node-files": f"{STEM}.nod.xml",
    "--edge-files": f"{STEM}.edg.xml",
    "--connection-files": f"{STEM}.con.xml",
    "--tllogic-files": f"{STEM}.tll.xml",
}
OPTIONS: tuple[str, ...] = (
    "--offset.disable-normalization",  # keep the junction centre at (0, 0) and our netOffset
    "--no-turnarounds",
    "--junctions.corner-detail",
    "5",
    "--precision",
    "2",
    "--no-warnings",  # netconvert only warns that permissive lefts are fast; nothing to fix
)
NET_FILE_NAME = f"{STEM}.net.xml"
_HEADER_COMMENT = re.compile(rb"<!-- generated on .*?-->\s*", re.DOTALL)


class NetworkBuildError(RuntimeError):
    """netconvert failed or is missing; the message carries its output."""


def sumo_env_vars() -> dict[str, str]:
    """SUMO_HOME and the PROJ database shipped with eclipse-sumo (already set values win).

    Without PROJ_DATA / PROJ_LIB, SUMO's PROJ prints 'Cannot find proj.db' (UTM still works).
    """
    proj = os.environ.get("PROJ_DATA") or str(Path(sumo.SUMO_HOME) / "data" / "proj")
    return {
        "SUMO_HOME": os.environ.get("SUMO_HOME", sumo.SUMO_HOME),
        "PROJ_DATA": proj,
        "PROJ_LIB": os.environ.get("PROJ_LIB", proj),
    }


def proj_env() -> dict[str, str]:
    """The process environment plus `sumo_env_vars()`, for running SUMO binaries."""
    return {**os.environ, **sumo_env_vars()}


def input_hash() -> str:
    """Hash of the plain files, the options and the netconvert binary: the cache key."""
    digest = hashlib.sha256()
    for flag, name in INPUTS.items():
        digest.update(flag.encode())
        digest.update((WORLD_DIR / name).read_bytes())
    digest.update("\0".join(OPTIONS).encode())
    digest.update(_netconvert_identity().encode())
    return digest.hexdigest()[:16]


def _netconvert() -> str:
    return sumolib.checkBinary("netconvert")


def _netconvert_identity() -> str:
    """The netconvert binary as its real path, size and modification time: another SUMO (an
    upgrade, another install) is another key. Asking it `--version` instead started a process
    at every run, 70 ms before the rig could spawn its own."""
    path = Path(_netconvert()).resolve()
    stat = path.stat()
    return f"{path}\0{stat.st_size}\0{stat.st_mtime_ns}"


def default_build_dir() -> Path:
    """Where built networks are cached unless told otherwise: $RLRWS_HIL_BUILD_DIR or
    ~/.cache/rlrws-hil/world (outside the checkout so parallel clones share it)."""
    env = os.environ.get("RLRWS_HIL_BUILD_DIR")
    if env:
        return Path(env)
    cache = Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache"))
    return cache / "rlrws-hil" / "world"


def build_network(out_dir: Path | None = None) -> Path:
    """Return the path of the built `.net.xml`, running netconvert only if it is not cached.

    The build happens in a temporary folder renamed into place, so concurrent callers never
    see a half-written network.
    """
    root = Path(out_dir) if out_dir is not None else default_build_dir()
    target_dir = root / f"{NETWORK_ID}-{input_hash()}"
    net_file = target_dir / NET_FILE_NAME
    if net_file.is_file():
        return net_file
    root.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=root, prefix=".build-") as tmp:
        tmp_dir = Path(tmp)
        cmd = [_netconvert()]
        for flag, name in INPUTS.items():
            cmd += [flag, str(WORLD_DIR / name)]
        cmd += [*OPTIONS, "--output-file", NET_FILE_NAME]
        proc = subprocess.run(
            cmd, cwd=tmp_dir, capture_output=True, text=True, env=proj_env(), check=False
        )
        built = tmp_dir / NET_FILE_NAME
        if proc.returncode != 0 or not built.is_file():
            raise NetworkBuildError(
                f"netconvert failed (exit {proc.returncode}): {proc.stderr.strip() or proc.stdout}"
            )
        built.write_bytes(_HEADER_COMMENT.sub(b"", built.read_bytes(), count=1))
        try:
            tmp_dir.rename(target_dir)
        except OSError:
            if not net_file.is_file():  # not a lost race with another builder: a real error
                raise
        else:
            tmp_dir.mkdir()  # TemporaryDirectory cleans up the path it created
    return net_file
