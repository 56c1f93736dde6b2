"""Debian's Chromium as the reports' and the display's screenshots and browser tests start it:
headless and offline (no first-run page, no update, sync or background traffic, which this
project's closed network would refuse many times a start), driven by Playwright with that
executable, never a browser Playwright downloads. Playwright is a test dependency."""

from __future__ import annotations

from pathlib import Path

CHROMIUM = Path("/usr/bin/chromium")
"""Debian's package `chromium` (`.ci/run` installs it where apt works)."""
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
MISSING = f"no Chromium at {CHROMIUM} (apt-get install -y chromium)"
"""What a screenshot or a browser test says where the browser is not installed."""
