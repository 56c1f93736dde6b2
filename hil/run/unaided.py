"""Every warner run's paired unaided run: the same scenario, seed and traffic with no warner
and the driver's unaided form (`DriverSpec.unaided`: the driver drives by the light alone),
run once per (scenario, seed, driver) and code version and kept in a cache on disk.

The unaided scenario (`unaided_scenario`) is the effective scenario with what only the
processes see taken out (`SYSTEM_FIELDS`): the warner (`none`, so no process starts: SUMO
alone), its settings, the faults (every kind acts on the RSU, the OBU, a link or the warner's
process), the link, the V2X security, the extra RSUs, the OBU's sensors and the acceptance
checks; the driver is its unaided form. Its key
(`unaided_key`) is a hash of that scenario's file content (its seed and driver in it) and the
code version (`code_version`: a hash of every Python source of the project, so a change to
the rig is a new entry). Always lockstep: with no process a run's trajectory does not depend
on the time mode.

The cache (`UnaidedCache`) is a folder, `$RLRWS_HIL_UNAIDED_DIR` or
`~/.cache/rlrws-hil/unaided` (beside the network cache, `hil.world.network`), holding one
folder per key: the unaided run's own folder (trajectory.csv, metrics.json, run.json) and its
`outcome.json` (`hil.judge.vs_unaided.Outcome`). An entry is run in a private temporary folder
and renamed into place, so two processes computing one key at once both finish and one entry
stays; a half-written entry is never read. The warner run's metrics.json names the entry by
its `unaided_key` in run.json (metrics.json changes only when a result does).
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import shutil
import tempfile
from collections.abc import Callable
from functools import lru_cache
from pathlib import Path

from hil.judge.vs_unaided import Outcome, Unaided
from hil.scenarios.model import Scenario
from hil.scenarios.warners import NO_WARNER
from rlrws.common import cython_build

CACHE_ENV = "RLRWS_HIL_UNAIDED_DIR"
OUTCOME_FILE = "outcome.json"
CODE_PACKAGES = ("rlrws", "rsu_sim", "obu_sim", "hil")
"""The packages whose sources make the code version."""

UnaidedRun = Callable[[Scenario, Path], Outcome]
"""Runs the unaided scenario into the folder given and returns its outcome (the rig's
`run_scenario` with warner `none`, handed in: this module is below the rig's lifecycle)."""


class UnaidedError(RuntimeError):
    """The unaided run of a scenario could not be carried out."""


def code_version(root: Path | None = None) -> str:
    """A hash of every Python source of the project's packages: a change to any of them is a
    new version (commits or not). What a build writes into the packages' `_build` folders
    (the kernels' copy of their source, `rlrws.prediction.kernels_build`) is not a source."""
    root = root or Path(__file__).resolve().parents[2]
    digest = hashlib.sha256()
    for package in CODE_PACKAGES:
        for path in sorted((root / package).rglob("*.py")):
            if cython_build.BUILD_DIR_NAME in path.relative_to(root).parts:
                continue
            digest.update(path.relative_to(root).as_posix().encode())
            digest.update(path.read_bytes())
    return "src-" + digest.hexdigest()[:12]


@lru_cache(maxsize=1)
def _this_code_version() -> str:
    return code_version()


def default_cache_dir() -> Path:
    """$RLRWS_HIL_UNAIDED_DIR, or ~/.cache/rlrws-hil/unaided (outside the checkout, so
    parallel clones and a campaign's workers share it)."""
    env = os.environ.get(CACHE_ENV)
    if env:
        return Path(env)
    cache = Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache"))
    return cache / "rlrws-hil" / "unaided"


SYSTEM_FIELDS = (
    "warner_settings",
    "warner_app",
    "faults",
    "acceptance",
    "link",
    "v2x_security",
    "rsus",
    "radar_range_m",
    "v2x_range_m",
    "v2v_range_m",
    "lead_info",
    "builtin_order",
)
"""The scenario's fields that only the system sees (its warner, the V2X, the OBU's sensors,
the checks) or that only place it in the built-in set: the unaided run takes their defaults,
and a name and description of its own, so scenarios that differ only there share one unaided
run."""
UNAIDED_NAME = "unaided"


def unaided_scenario(scenario: Scenario) -> Scenario:
    """The effective scenario without the system: no warner and the defaults of every field
    only the system sees (`SYSTEM_FIELDS`), and the driver's unaided form."""
    fields = Scenario.model_fields
    defaults = {f: fields[f].get_default(call_default_factory=True) for f in SYSTEM_FIELDS}
    return scenario.model_copy(
        update={
            **defaults,
            "name": UNAIDED_NAME,
            "description": "the scenario without the system: the driver by the light alone",
            "warner": NO_WARNER,
            "driver": scenario.driver.unaided(),
        }
    )


def unaided_key(unaided: Scenario, code: str | None = None) -> str:
    """The cache key of an unaided scenario: its content (seed and driver included) and the
    code version."""
    body = json.dumps(
        {"scenario": unaided.model_dump(mode="json"), "code_version": code or _this_code_version()},
        sort_keys=True,
    )
    return "unaided-" + hashlib.sha256(body.encode()).hexdigest()[:16]


class UnaidedCache:
    """The unaided runs on disk, one folder per key (see the module's docstring)."""

    def __init__(self, root: Path | None = None, code: str | None = None) -> None:
        self.root = Path(root) if root is not None else default_cache_dir()
        self.code = code

    def entry(self, key: str) -> Path:
        return self.root / key

    def lookup(self, key: str) -> Outcome | None:
        """The outcome cached under `key`, or None."""
        path = self.entry(key) / OUTCOME_FILE
        try:
            data = json.loads(path.read_text(encoding="utf-8"))
        except FileNotFoundError:
            return None
        except (OSError, json.JSONDecodeError) as err:
            raise UnaidedError(f"{path}: unreadable unaided outcome: {err}") from None
        return Outcome.from_json(data)

    def get(self, scenario: Scenario, run: UnaidedRun) -> Unaided:
        """The unaided run of the effective `scenario`: from the cache, or run now with `run`
        and stored (atomically: see the module's docstring)."""
        unaided = unaided_scenario(scenario)
        key = unaided_key(unaided, self.code)
        outcome = self.lookup(key)
        if outcome is None:
            outcome = self._compute(unaided, key, run)
        return Unaided(outcome, unaided.driver.name, key, self.entry(key))

    def _compute(self, unaided: Scenario, key: str, run: UnaidedRun) -> Outcome:
        self.root.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(prefix=f".{key}-", dir=self.root))
        try:
            outcome = run(unaided, tmp)
            (tmp / OUTCOME_FILE).write_text(
                json.dumps(outcome.to_json(), sort_keys=True, indent=2) + "\n", encoding="utf-8"
            )
            try:
                os.rename(tmp, self.entry(key))
            except OSError:  # another process stored the key first: keep its entry
                if self.lookup(key) is None:
                    raise
        finally:
            with contextlib.suppress(FileNotFoundError):
                shutil.rmtree(tmp)
        return outcome
