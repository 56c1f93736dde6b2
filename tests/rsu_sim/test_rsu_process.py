"""The rsu-sim process's start-up."""

from __future__ import annotations

import subprocess
import sys

import pytest

pytestmark = pytest.mark.processes


def test_rsu_sim_starts_without_numpy() -> None:
    """Nothing rsu-sim does needs NumPy (the core's types import it only to check types): not
    importing it halves the process's start-up CPU, on the CPU the rig and the simulators
    share while the warner starts (`hil.cpus`)."""
    code = "import sys, rsu_sim.main; print('numpy' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"
