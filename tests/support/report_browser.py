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

from hil.writeup.browser import CHROMIUM, CHROMIUM_ARGS, MISSING


def need_chromium() -> None:
    """Skip, saying why, where the browser is not installed (.ci/run installs it where apt
    works)."""
    if not CHROMIUM.is_file():
        pytest.skip(MISSING)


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


def verdict_backgrounds(page: Page) -> dict[str, set[tuple[int, int, int]]]:
    """The background colours of the page's verdict cells (`td.verdict`, report.css) by the
    verdict they say (their text: PASS, FAIL, ERROR, passed, ...), as the browser paints them."""
    cells = page.eval_on_selector_all(
        "td.verdict",
        "cells => cells.map(c => [c.textContent.trim(), getComputedStyle(c).backgroundColor])",
    )
    out: dict[str, set[tuple[int, int, int]]] = {}
    for text, css in cells:
        rgb = tuple(int(float(v)) for v in css[css.index("(") + 1 : css.index(")")].split(",")[:3])
        out.setdefault(text.upper(), set()).add(rgb)  # type: ignore[arg-type]
    return out


VERDICT_WORDS = {"PASS": "PASS", "PASSED": "PASS", "FAIL": "FAIL", "FAILED": "FAIL",
                 "ERROR": "ERROR"}  # fmt: skip
"""A verdict cell's text (the run, suite and acceptance reports' PASS, the campaign's passed)
to the verdict it says."""


def assert_verdicts_coloured(page: Page, expected: set[str]) -> None:
    """The page's verdict cells say each of `expected` (PASS, FAIL, ERROR) and each is filled
    with its verdict's colour: green for a pass, red for a failure, orange for an error."""
    backgrounds = verdict_backgrounds(page)
    said = {VERDICT_WORDS[text] for text in backgrounds}
    assert expected <= said, backgrounds
    for text, colours in backgrounds.items():
        for r, g, b in colours:
            match VERDICT_WORDS[text]:
                case "PASS":
                    assert g > r and g > b, (text, r, g, b)
                case "ERROR":
                    assert r > g > b + 40, (text, r, g, b)
                case "FAIL":
                    assert r > g + 20 and abs(g - b) < 20, (text, r, g, b)
