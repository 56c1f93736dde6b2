"""A report page opened from its file in Debian's headless Chromium, driven by Playwright
(never a downloaded browser): what the reports' player shows, as pixels."""

from __future__ import annotations

import io
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import numpy as np
import pytest
from PIL import Image
from playwright.sync_api import Page, sync_playwright

CHROMIUM = Path("/usr/bin/chromium")
CHROMIUM_ARGS = (
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
)


def need_chromium() -> None:
    """Skip, saying why, where the browser is not installed (.ci/run installs it where apt
    works)."""
    if not CHROMIUM.is_file():
        pytest.skip(f"no Chromium at {CHROMIUM} (apt-get install -y chromium)")


@contextmanager
def opened(path: Path) -> Iterator[tuple[Page, list[str]]]:
    """The page of `path` (file://, no server) and the errors its scripts raised."""
    need_chromium()
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=str(CHROMIUM), args=list(CHROMIUM_ARGS))
        try:
            page = browser.new_page(viewport={"width": 1000, "height": 900})
            errors: list[str] = []
            page.on("pageerror", lambda err: errors.append(str(err)))
            page.goto(path.resolve().as_uri())
            yield page, errors
        finally:
            browser.close()


def show_warning(page: Page, player: str, index: int) -> None:
    """Move player `player`'s slider to its warning `index`, as a reader's drag does."""
    page.eval_on_selector(
        f'section[data-player="{player}"] input.slider',
        "(el, i) => { el.value = String(i); el.dispatchEvent(new Event('input')); }",
        index,
    )


def cue_pixels(page: Page, player: str) -> np.ndarray:
    """The RGB pixels of player `player`'s cue canvas, from a screenshot."""
    png = page.locator(f'section[data-player="{player}"] canvas.cue').screenshot()
    return np.asarray(Image.open(io.BytesIO(png)).convert("RGB")).astype(int)


def matching(pixels: np.ndarray, rgb: tuple[int, int, int], tolerance: int = 4) -> np.ndarray:
    """Where the pixels are `rgb` (within `tolerance` per channel)."""
    return np.all(np.abs(pixels - np.asarray(rgb)) <= tolerance, axis=-1)
