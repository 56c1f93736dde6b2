"""Debian's chromium driven by Playwright for the display's browser tests (the browser and its
flags of `hil.display.screenshots`), and `rlrws-display` started as a user starts it (its
console script, a process of its own)."""

from __future__ import annotations

import contextlib
import io
import shutil
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest
from PIL import Image

from hil.writeup.browser import CHROMIUM, MISSING

needs_chromium = pytest.mark.skipif(not CHROMIUM.exists(), reason=MISSING)
START_TIMEOUT_S = 30.0
TOLERANCE = 12
"""How far (per channel) a painted pixel may be from its colour: the canvas's rounding."""


def display_command() -> list[str]:
    """`rlrws-display` beside this Python, else its module."""
    script = Path(sys.executable).with_name("rlrws-display")
    found = script if script.exists() else shutil.which("rlrws-display")
    return [str(found)] if found else [sys.executable, "-m", "hil.display.main"]


@contextlib.contextmanager
def display_process(*args: str) -> Iterator[str]:
    """`rlrws-display ARGS` while the context lasts; the base URL it printed."""
    proc = subprocess.Popen(
        [*display_command(), *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        assert proc.stdout is not None
        line = proc.stdout.readline()  # "rlrws-display: driver view URL/  rig view URL/rig"
        if "driver view " not in line:
            proc.kill()
            _out, err = proc.communicate(timeout=START_TIMEOUT_S)
            raise RuntimeError(f"rlrws-display did not start: {line}{err}")
        yield line.split("driver view ", 1)[1].split()[0].rstrip("/")
    finally:
        proc.terminate()
        proc.wait(timeout=START_TIMEOUT_S)


def png_image(png: bytes) -> Image.Image:
    return Image.open(io.BytesIO(png)).convert("RGB")


def near(pixel: tuple[int, ...], rgb: tuple[int, int, int], tolerance: int = TOLERANCE) -> bool:
    """Whether `pixel` is `rgb` to within `tolerance` per channel (the canvas's rounding)."""
    return all(abs(a - b) <= tolerance for a, b in zip(pixel, rgb, strict=False))
