"""Screenshots of the display's two views from a recording, for the docs (`docs/figures/`):

    python -m hil.display.screenshots --replay RECORDING.mcap --out docs/figures [--at T]

It serves the recording with `rlrws-display` (a process of its own, as a user starts it),
seeks it to `T` (default: the driving warner's strongest warning) and takes the driver's view
and the rig's view in Debian's chromium (Playwright, headless, offline):
`display-driver.png` and `display-rig.png`. Playwright is a test dependency
(`pip install -e .[test]`); the browser is `/usr/bin/chromium`.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
from pathlib import Path

from hil.display.frames import FrameBuilder
from hil.display.recording import Recording, RecordingError, load_recording
from hil.writeup.browser import CHROMIUM, CHROMIUM_ARGS

DRIVER_PNG = "display-driver.png"
RIG_PNG = "display-rig.png"
PAGE_TIMEOUT_MS = 30_000


def strongest_warning_s(recording: Recording) -> float:
    """The time of the driving warner's largest warning value (the first of equals)."""
    builder = FrameBuilder(utc_epoch=recording.utc_epoch)
    best: tuple[float, float] | None = None
    for s in recording.samples:
        for frame in builder.frames(s.suffix, s.publisher, s.payload, s.created_s):
            driving = frame["type"] == "warning" and frame["driving"]
            if driving and (best is None or frame["value"] > best[0]):
                best = (frame["value"], frame["t_s"])
    if best is None:
        raise RecordingError(f"{recording.path} holds no warning of the driving warner")
    return best[1]


def take(recording: Path, out_dir: Path, at_s: float | None) -> list[Path]:
    """Both views of `recording` at `at_s` (None: its strongest warning) into `out_dir`."""
    from playwright.sync_api import sync_playwright  # a test dependency: only here

    rec = load_recording(recording)
    t_s = strongest_warning_s(rec) if at_s is None else at_s
    out_dir.mkdir(parents=True, exist_ok=True)
    command = [sys.executable, "-m", "hil.display.main", "--replay", str(recording)]
    proc = subprocess.Popen(command, stdout=subprocess.PIPE, text=True)
    try:
        assert proc.stdout is not None
        line = proc.stdout.readline()
        if "driver view " not in line:
            raise RecordingError(f"rlrws-display did not start: {line.strip()}")
        url = line.split("driver view ", 1)[1].split()[0].rstrip("/")
        with sync_playwright() as pw:
            browser = pw.chromium.launch(executable_path=str(CHROMIUM), args=list(CHROMIUM_ARGS))
            shots = [
                _shot(browser, f"{url}/", t_s, out_dir / DRIVER_PNG, (760, 640)),
                _shot(browser, f"{url}/rig", t_s, out_dir / RIG_PNG, (1300, 820)),
            ]
            browser.close()
        return shots
    finally:
        proc.terminate()
        proc.wait(timeout=10)


def _shot(browser: object, url: str, t_s: float, path: Path, size: tuple[int, int]) -> Path:
    page = browser.new_page(viewport={"width": size[0], "height": size[1]})  # type: ignore[attr-defined]
    page.set_default_timeout(PAGE_TIMEOUT_MS)
    page.goto(url)
    page.wait_for_function("document.body.dataset.connected === 'true'")
    if page.text_content("#play") == "pause":
        page.click("#play")
    page.wait_for_function("document.body.dataset.paused === 'true'")
    page.eval_on_selector(
        "#seek", "(el, t) => { el.value = t; el.dispatchEvent(new Event('change')); }", t_s
    )
    page.wait_for_function(f"Math.abs(Number(document.body.dataset.t) - {t_s}) < 0.01")
    page.wait_for_timeout(300)  # one repaint of the diagram (requestAnimationFrame)
    page.screenshot(path=str(path))
    page.close()
    return path


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m hil.display.screenshots", description=__doc__)
    parser.add_argument("--replay", type=Path, required=True, metavar="RECORDING.mcap")
    parser.add_argument("--out", type=Path, required=True, help="folder of the PNGs")
    parser.add_argument("--at", type=float, help="run time to show (default: strongest warning)")
    args = parser.parse_args(argv)
    try:
        shots = take(args.replay, args.out, args.at)
    except RecordingError as err:
        print(f"hil.display.screenshots: {err}", file=sys.stderr)
        return 2
    for shot in shots:
        print(shot)
    return 0


if __name__ == "__main__":
    sys.exit(main())
