"""Zenoh's receiving threads keep their Python thread state where the process asks for it."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

pytestmark = pytest.mark.processes

SAMPLES = 40


def _counts(mode: str) -> list[int]:
    out = subprocess.run(
        [sys.executable, "-m", "support.thread_state_probe", mode, str(SAMPLES)],
        env={**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)},
        capture_output=True,
        text=True,
        timeout=60,
        check=False,
    )
    assert out.returncode == 0, out.stderr
    counts: list[int] = json.loads(out.stdout.splitlines()[-1])
    assert len(counts) == SAMPLES
    return counts


def test_without_keep_every_callback_gets_a_fresh_thread_state() -> None:
    """What `keep` saves: zenoh-python's callback in its own thread starts from a new state."""
    assert set(_counts("plain")) == {0}


def test_with_keep_a_receiving_threads_callbacks_share_its_state() -> None:
    counts = _counts("keep")
    # each thread's first callback sees 0, its later ones what came before them there
    assert counts.count(0) <= 4  # Zenoh's receiving threads, at most
    assert max(counts) >= SAMPLES // 4
