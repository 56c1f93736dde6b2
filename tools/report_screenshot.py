"""Screenshots of the HTML reports as a reader sees them, for the docs:

    python tools/report_screenshot.py FOLDER [--at-s T] [--out PNG]
    python tools/report_screenshot.py FOLDER --page [--from CSS] [--height PX] [--out PNG]

opens FOLDER/report.html (a run's, the suite's, an acceptance plan's or a campaign's) from its
file in Debian's headless Chromium (/usr/bin/chromium, driven by Playwright; no server).
Without `--page`: a run report's player, its slider moved to the last warning at or before T
s (default 30: single-red's driver braking at a yellow), the player's section saved. With
`--page`: the page itself, from its top (or from the element `--from` selects) down to
`--height` px (default 1600), at a reader's window width.

The screenshots in docs/figures/ (each from a fresh run of the code):

- report-player.png: `rlrws-hil run single-red --out out/single-red`, then this on
  `out/single-red`; report-run.png: the same folder with `--page`.
- report-suite.png: `rlrws-hil suite --scenario single-red --out out/suite`, `--page`.
- report-acceptance.png: `rlrws-hil accept tools/report_screenshot_plan.toml --out
  out/accept`, `--page`; report-acceptance-error.png: the same plan with a warner under test
  that exits at once (`--warner-cmd "sh -c 'echo warner starting; echo fatal: no calibration
  file >&2; exit 3'"`, into out/accept-crash), `--page --from "h2[id='SHOT-CHECKS']" --height 520`.
- report-campaign.png: `rlrws-hil campaign smoke --out out/campaign`, `--page`.

Exit status 2 for a folder without a report (or, for the player, without player.json) or a
missing browser.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from playwright.sync_api import Page, sync_playwright

from hil.writeup.browser import CHROMIUM, CHROMIUM_ARGS, MISSING

WIDTH_PX = 1000
"""The window's width: a laptop's browser window, the reports' max-width and a margin."""


def warning_index(run_dir: Path, at_s: float) -> int:
    """The last warning at or before `at_s` in the run's player.json (the first if none)."""
    times = json.loads((run_dir / "player.json").read_text(encoding="utf-8"))["warnings"]["t_s"]
    return max((i for i, t in enumerate(times) if t <= at_s), default=0)


def shoot_player(page: Page, index: int, out: Path) -> str:
    """The run report's player at warning `index`."""
    page.eval_on_selector(
        "section.player[data-player] input.slider",
        "(el, i) => { el.value = String(i); el.dispatchEvent(new Event('input')); }",
        index,
    )
    page.locator("section.player[data-player]").first.screenshot(path=str(out))
    return f"the player at warning {index}"


def shoot_page(page: Page, start: str | None, height_px: int, out: Path) -> str:
    """The page from its top, or from the first element `start` selects, `height_px` down."""
    top = 0.0
    if start is not None:
        box = page.locator(start).first.bounding_box()
        if box is None:
            raise LookupError(f"nothing on the page matches {start!r}")
        top = box["y"]
    total = page.evaluate("document.documentElement.scrollHeight")
    clip = {"x": 0, "y": top, "width": WIDTH_PX, "height": min(height_px, total - top)}
    page.screenshot(path=str(out), full_page=True, clip=clip)
    return f"the page from {start or 'its top'}, {clip['height']:.0f} px"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("folder", type=Path, help="the report's folder (holds report.html)")
    parser.add_argument("--page", action="store_true", help="the page, not the run's player")
    parser.add_argument("--at-s", type=float, default=30.0, help="the player's warning time")
    parser.add_argument("--from", dest="start", metavar="CSS", help="--page: start here")
    parser.add_argument("--height", type=int, default=1600, help="--page: px from the start")
    parser.add_argument("--out", type=Path, default=Path("docs/figures/report-player.png"))
    args = parser.parse_args(argv)
    page_file = args.folder / "report.html"
    if not page_file.is_file() or not (args.page or (args.folder / "player.json").is_file()):
        needs = "report.html" if args.page else "report.html and player.json"
        print(f"error: {args.folder} holds no {needs}", file=sys.stderr)
        return 2
    if not CHROMIUM.is_file():
        print(f"error: {MISSING}", file=sys.stderr)
        return 2
    args.out.parent.mkdir(parents=True, exist_ok=True)
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=str(CHROMIUM), args=list(CHROMIUM_ARGS))
        try:
            page = browser.new_page(viewport={"width": WIDTH_PX, "height": 900})
            page.goto(page_file.resolve().as_uri())
            page.wait_for_load_state("load")  # the figures, from beside the report
            if args.page:
                what = shoot_page(page, args.start, args.height, args.out)
            else:
                what = shoot_player(page, warning_index(args.folder, args.at_s), args.out)
        except LookupError as err:
            print(f"error: {page_file}: {err}", file=sys.stderr)
            return 2
        finally:
            browser.close()
    print(f"{args.out}: {what} of {page_file}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
