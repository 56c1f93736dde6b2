"""The display in a real browser (Debian's chromium driven by Playwright) against replayed
recordings: the circle's colour and diameter are the warning's (a pixel check against
`rlrws.common.display`), flagged warnings and holds are shown in words and never green, and
the page reconnects after its server restarts.

The warnings are a recording made for the test with the project's recording writer
(`support.display_recordings`), so that each case is one warning a seek reaches; one browser
and one display serve the whole module.
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from playwright.sync_api import Browser, Page, sync_playwright
from support.display_browser import (
    TOLERANCE,
    display_process,
    near,
    needs_chromium,
    png_image,
)
from support.display_recordings import warning, write_warnings_recording
from support.shared_runs import SharedRuns

from hil.display.frames import FrameBuilder
from hil.display.recording import load_recording
from hil.run.participants import RECORDING_FILE, WARNER
from hil.writeup.browser import CHROMIUM, CHROMIUM_ARGS
from rlrws.bus.config import free_port
from rlrws.common.display import CUE_RGB, GREEN, warning_cue
from rlrws.messages.heartbeat import Heartbeat

pytestmark = [pytest.mark.processes, needs_chromium]

CUE_PX = 360
"""The driver's canvas (`templates/driver.html`): the largest circle is 360 px across."""
BACKGROUND = (17, 17, 17)
ADVICE_VALUES = (-20.0, 5.0, 30.0, 60.5, 100.0)
"""Known warning values, one of each band and the ends of the range, at t = 1, 2, ..."""
CASES: dict[str, dict[str, Any]] = {
    "degraded": {"status": "degraded", "color": "none", "diameter": 0.0, "reason": "stale: spat"},
    "no_spat": {"status": "no_spat", "color": "none", "diameter": 0.0, "reason": "no SPaT"},
    "passed": {"status": "passed", "color": "none", "diameter": 0.0, "reason": "past the bar"},
    "invalid_input": {"status": "invalid_input", "color": "none", "diameter": 0.0},
    # a broken warner's green on a degraded warning is not shown either
    "green_degraded": {"status": "degraded", "color": "green", "diameter": 0.5},
    "hold": {"reason": "ok; hold", "advised_accel_mps2": 0.0},
    "green_hold": {"reason": "ok; hold", "color": "green", "diameter": 0.2},
    # the page paints the message's colour, whatever the value would give
    "own_colour": {"color": "green", "diameter": 0.7},
}
CASE_VALUES = {"hold": 10.0, "green_hold": -20.0, "own_colour": 80.0}
CASE_T = {name: float(len(ADVICE_VALUES) + 1 + i) for i, name in enumerate(CASES)}
RESTART_T = max(CASE_T.values()) + 1.0
"""The warner stops 0.5 s after the last case's warning and is back with a warning at
`RESTART_T` (an advice of 30)."""


@pytest.fixture(scope="module")
def recording(tmp_path_factory: pytest.TempPathFactory) -> Path:
    warnings = [warning(float(i + 1), v) for i, v in enumerate(ADVICE_VALUES)]
    warnings += [warning(CASE_T[n], CASE_VALUES.get(n, 0.0), **f) for n, f in CASES.items()]
    warnings.append(warning(RESTART_T, 30.0))
    restart = [
        (RESTART_T - 0.5, Heartbeat(name=WARNER, state="stopping")),
        (RESTART_T - 0.3, Heartbeat(name=WARNER, state="ok", ready=False)),
    ]
    path = tmp_path_factory.mktemp("browser") / "cues.mcap"
    return write_warnings_recording(path, warnings, restart)


@pytest.fixture(scope="module")
def browser() -> Iterator[Browser]:
    with sync_playwright() as pw:
        chromium = pw.chromium.launch(executable_path=str(CHROMIUM), args=list(CHROMIUM_ARGS))
        yield chromium
        chromium.close()


@pytest.fixture(scope="module")
def display(recording: Path) -> Iterator[str]:
    with display_process("--replay", str(recording)) as url:
        yield url


def _paused(page: Page, url: str) -> Page:
    """`page` at `url`, connected, with the replay paused (what it shows is then what a seek
    asks for, however slow the page is to start)."""
    page.goto(url)
    page.wait_for_function("document.body.dataset.connected === 'true'")
    if page.text_content("#play") == "pause":
        page.click("#play")
    page.wait_for_function("document.body.dataset.paused === 'true'")
    return page


@pytest.fixture(scope="module")
def driver(browser: Browser, display: str) -> Iterator[Page]:
    page = _paused(browser.new_page(viewport={"width": 800, "height": 700}), f"{display}/")
    yield page
    page.close()


def _seek(page: Page, t_s: float) -> None:
    """Seek the paused replay to `t_s` with the page's slider."""
    page.eval_on_selector(
        "#seek", "(el, t) => { el.value = t; el.dispatchEvent(new Event('change')); }", t_s
    )


def _show(page: Page, t_s: float) -> Any:
    """Seek the replay to just after the warning of `t_s`; the canvas's pixels once the page
    shows it."""
    _seek(page, t_s + 0.2)
    page.wait_for_function(f"Number(document.body.dataset.warningT) === {t_s}")
    return png_image(page.locator("#cue").screenshot())


def _diameter_px(image: Any, rgb: tuple[int, int, int]) -> int:
    """The width of the circle of colour `rgb` across the canvas's middle row."""
    row = [image.getpixel((x, CUE_PX // 2)) for x in range(CUE_PX)]
    return sum(near(p, rgb) for p in row)


def _greens(image: Any) -> int:
    """How many pixels of the canvas are the cue's green."""
    pixels = np.asarray(image, dtype=int)
    return int(np.all(np.abs(pixels - CUE_RGB[GREEN]) <= TOLERANCE, axis=-1).sum())


@pytest.mark.parametrize("value", ADVICE_VALUES)
def test_the_circle_has_the_colour_and_diameter_of_the_warning(driver: Page, value: float) -> None:
    image = _show(driver, float(ADVICE_VALUES.index(value) + 1))
    cue = warning_cue(value)
    assert near(image.getpixel((CUE_PX // 2, CUE_PX // 2)), CUE_RGB[cue.color])
    assert _diameter_px(image, CUE_RGB[cue.color]) == pytest.approx(cue.diameter * CUE_PX, abs=3)
    assert "kind-advice" in (driver.get_attribute("#headline", "class") or "")


@pytest.mark.parametrize(
    "case", ["degraded", "no_spat", "passed", "invalid_input", "green_degraded"]
)
def test_a_warning_without_advice_is_said_and_paints_no_circle(driver: Page, case: str) -> None:
    image = _show(driver, CASE_T[case])
    assert near(image.getpixel((CUE_PX // 2, CUE_PX // 2)), BACKGROUND)
    assert _greens(image) == 0
    status = CASES[case]["status"]
    assert f"kind-{status}" in (driver.get_attribute("#headline", "class") or "")
    headline = driver.text_content("#headline") or ""
    assert ("PAST" if status == "passed" else "NO ADVICE") in headline


@pytest.mark.parametrize("case", ["hold", "green_hold"])
def test_a_hold_is_said_and_never_green(driver: Page, case: str) -> None:
    image = _show(driver, CASE_T[case])
    assert _greens(image) == 0
    assert "HOLD" in (driver.text_content("#headline") or "")
    assert "kind-hold" in (driver.get_attribute("#headline", "class") or "")
    if case == "hold":  # the gate's raised value, yellow: the message's own circle
        assert near(image.getpixel((CUE_PX // 2, CUE_PX // 2)), CUE_RGB["yellow"])


def test_the_page_paints_the_messages_colour_not_its_own(driver: Page) -> None:
    """A warning of 80 that says green (no warner of this project sends it) is painted green at
    its own diameter: the page computes no colour of its own from the value."""
    image = _show(driver, CASE_T["own_colour"])
    assert _diameter_px(image, CUE_RGB[GREEN]) == pytest.approx(0.7 * CUE_PX, abs=3)
    assert warning_cue(80.0).color != GREEN


def test_a_warner_that_restarts_is_said_and_blanks_the_circle(driver: Page) -> None:
    _seek(driver, RESTART_T - 0.4)
    driver.wait_for_function("document.body.dataset.kind === 'waiting'")
    assert "warner stopped" in (driver.text_content("#headline") or "")
    image = png_image(driver.locator("#cue").screenshot())
    assert near(image.getpixel((CUE_PX // 2, CUE_PX // 2)), BACKGROUND)
    image = _show(driver, RESTART_T)  # back: its next warning is shown
    assert near(image.getpixel((CUE_PX // 2, CUE_PX // 2)), CUE_RGB["yellow"])


def test_the_page_reconnects_after_its_server_restarts(browser: Browser, recording: Path) -> None:
    """The display server stops (its process ends) and starts again on the same port: the
    page says it lost it, reconnects by itself and shows the new source's warnings."""
    port = str(free_port())
    page = browser.new_page()
    with display_process("--replay", str(recording), "--port", port) as url:
        page.goto(f"{url}/")
        page.wait_for_function("document.body.dataset.connected === 'true'")
    page.wait_for_function("document.body.dataset.connected === 'false'")
    assert "reconnecting" in (page.text_content("#conn") or "")
    with display_process("--replay", str(recording), "--port", port, "--speed", "20"):
        page.wait_for_function("document.body.dataset.connected === 'true'")
        page.wait_for_function("Number(document.body.dataset.warnings) > 0")
        assert page.text_content("#conn") == "connected"
    page.close()


@pytest.mark.hil
def test_a_runs_raw_recording_shows_its_warnings_and_the_rig_view(
    browser: Browser, shared_runs: SharedRuns
) -> None:
    """single-red's recording as the rig leaves it (raw frames only): the rig view draws the
    run and its SPaT, and the driver's circle at t = 20 s is that warning's cue."""
    recording = shared_runs.run_ok("single-red").out_dir / RECORDING_FILE
    rec = load_recording(recording)
    builder = FrameBuilder(utc_epoch=rec.utc_epoch)
    frames = [
        f
        for s in rec.samples
        for f in builder.frames(s.suffix, s.publisher, s.payload, s.created_s)
    ]
    at_20 = next(f for f in frames if f["type"] == "warning" and f["t_s"] == 20.0)
    cue = warning_cue(at_20["value"])
    assert at_20["cue"] == {"color": cue.color, "diameter": cue.diameter}
    # the SPaT's phase and countdown, decoded as the warner reads them, are SUMO's
    spat = next(f for f in frames if f["type"] == "spat" and f["t_s"] >= 20.0)
    truth = next(f for f in frames if f["type"] == "signal" and f["t_s"] >= spat["t_s"])
    assert spat["phase"] == truth["state"] == "R"
    assert spat["countdown_s"] == pytest.approx(truth["end_s"] - spat["t_s"], abs=0.15)
    with display_process("--replay", str(recording), "--speed", "20") as url:
        rig = _paused(browser.new_page(viewport={"width": 1300, "height": 760}), f"{url}/rig")
        _seek(rig, spat["t_s"] + 0.5)
        rig.wait_for_function("Number(document.body.dataset.truth) > 100")
        rig.wait_for_function("document.getElementById('spat').textContent === 'R'")
        assert "rlrws-warner" in (rig.text_content("#warners") or "")
        rig.close()
        page = _paused(browser.new_page(viewport={"width": 800, "height": 700}), f"{url}/")
        image = _show(page, 20.0)
        page.close()
    assert near(image.getpixel((CUE_PX // 2, CUE_PX // 2)), CUE_RGB[cue.color])
    assert _diameter_px(image, CUE_RGB[cue.color]) == pytest.approx(cue.diameter * CUE_PX, abs=3)
