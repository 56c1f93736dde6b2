"""The command lines that re-run one run of the rig, or one replay, alone: what the suite's,
acceptance's and campaigns' JUnit cases and the campaign's `repro` column give a person to
paste. `rlrws-hil run` pairs the run with its unaided run and gives the warner its own CPU
while it starts, as the suite, acceptance and campaigns do; without `--out` its files go to
`out/<scenario>`, so the re-run leaves the original's folder as it was.
"""

from __future__ import annotations

import shlex
from collections.abc import Sequence


def run_command(
    scenario: str,
    *,
    warner: str | None,
    driver: str | None,
    seed: int | None,
    mode: str,
    shadows: Sequence[str] = (),
    warner_cmd: str | None = None,
    dut_timeout_s: float | None = None,
    decode: bool = False,
) -> str:
    """`rlrws-hil run SCENARIO ...` (a built-in name or a scenario file): `warner` or, for a
    command under test, `warner_cmd` with its silence limit; `driver` None keeps the
    scenario's; `seed` None (the scenario's own) is left to the scenario."""
    argv = ["rlrws-hil", "run", scenario, *_dut_args(warner, warner_cmd, dut_timeout_s)]
    if driver is not None:
        argv += ["--driver", driver]
    if seed is not None:
        argv += ["--seed", str(seed)]
    argv += ["--mode", mode]
    for shadow in shadows:
        argv += ["--shadow", shadow]
    if decode:
        argv.append("--decode")
    return shlex.join(argv)


def suite_command(scenario: str, *, seed: int | None, mode: str) -> str:
    """`rlrws-hil suite --scenario SCENARIO ...` into `out/repro/<scenario>`: the re-run of a
    suite's run that `rlrws-hil run` cannot give (a variant with warner settings of its own,
    `hil.suite.matrix.Variant.warner_settings`), with the rest of its scenario's runs."""
    argv = ["rlrws-hil", "suite", "--scenario", scenario, "--mode", mode]
    if seed is not None:
        argv += ["--seed", str(seed)]
    argv += ["--out", f"out/repro/{scenario}"]
    return shlex.join(argv)


def replay_command(
    recording: str,
    *,
    warner: str | None,
    mode: str,
    warner_cmd: str | None = None,
    dut_timeout_s: float | None = None,
) -> str:
    """`rlrws-hil replay RECORDING.mcap ...` into `warner` (None: the recording's own
    settings) or the command `warner_cmd`."""
    argv = ["rlrws-hil", "replay", recording, *_dut_args(warner, warner_cmd, dut_timeout_s)]
    argv += ["--mode", mode]
    return shlex.join(argv)


def _dut_args(warner: str | None, warner_cmd: str | None, dut_timeout_s: float | None) -> list[str]:
    """The device under test as `run` and `replay` take it: a command with its silence limit,
    else a registered warner (None: the default's)."""
    if warner_cmd is not None:
        timeout = ["--dut-timeout", f"{dut_timeout_s:g}"] if dut_timeout_s is not None else []
        return ["--warner-cmd", warner_cmd, *timeout]
    return ["--warner", warner] if warner is not None else []
