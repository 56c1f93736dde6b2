"""A screenshot of a run report's player (`report.html`, `hil.writeup.run_report`) as a
reader sees it, for the docs:

    python tools/report_screenshot.py RUN_DIR [--at-s T] [--out docs/figures/report-player.png]

opens RUN_DIR/report.html from its file in Debian's headless Chromium (/usr/bin/chromium,
driven by Playwright; no server), moves the player's slider to the last warning at or before
T s (default 30: single-red's driver braking at a yellow) and saves the player's section.
`docs/figures/report-player.png` is `rlrws-hil run single-red --out out/single-red` then this
on `out/single-red`. Exit status 2 for a folder without a report or a missing browser.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from playwright.sync_api import sync_playwright

CHROMIUM = Path("/usr/bin/chromium")
CHROMIUM_ARGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
]


def warning_index(run_dir: Path, at_s: float) -> int:
    """The last warning at or before `at_s` in the run's player.json (the first if none)."""
    times = json.loads((run_dir / "player.json").read_text(encoding="utf-8"))["warnings"]["t_s"]
    return max((i for i, t in enumerate(times) if t <= at_s), default=0)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run_dir", type=Path)
    parser.add_argument("--at-s", type=float, default=30.0)
    parser.add_argument("--out", type=Path, default=Path("docs/figures/report-player.png"))
    args = parser.parse_args(argv)
    page_file = args.run_dir / "report.html"
    if not page_file.is_file() or not (args.run_dir / "player.json").is_file():
        print(f"error: {args.run_dir} holds no report.html and player.json", file=sys.stderr)
        return 2
    if not CHROMIUM.is_file():
        print(f"error: no Chromium at {CHROMIUM} (apt-get install -y chromium)", file=sys.stderr)
        return 2
    index = warning_index(args.run_dir, args.at_s)
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=str(CHROMIUM), args=CHROMIUM_ARGS)
        try:
            page = browser.new_page(viewport={"width": 1000, "height": 900})
            page.goto(page_file.resolve().as_uri())
            page.eval_on_selector(
                "section.player[data-player] input.slider",
                "(el, i) => { el.value = String(i); el.dispatchEvent(new Event('input')); }",
                index,
            )
            args.out.parent.mkdir(parents=True, exist_ok=True)
            page.locator("section.player[data-player]").first.screenshot(path=str(args.out))
        finally:
            browser.close()
    print(f"{args.out}: the player at warning {index} of {page_file}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
