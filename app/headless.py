"""Debian's Chromium under Playwright, for the browser tests, the soak bench and screenshots.

Never a downloaded browser: ``/usr/bin/chromium`` (``apt-get install chromium``), software
WebGL, and no background traffic.
"""

from __future__ import annotations

CHROMIUM = "/usr/bin/chromium"
ARGS = (
    "--no-sandbox",
    "--enable-unsafe-swiftshader",
    "--disable-background-networking",
    "--disable-component-update",
    "--no-first-run",
    "--disable-sync",
)
CONNECTED = "() => !document.body.innerText.includes('Connecting')"


# Software WebGL on a busy 2-core machine can take tens of seconds to mount a panel folder:
# every click and wait of a page gets this long, not Playwright's 30 s.
ACTION_TIMEOUT_MS = 90_000


def launch(playwright):
    """A headless Chromium browser."""
    return playwright.chromium.launch(executable_path=CHROMIUM, headless=True, args=list(ARGS))


def open_planner(browser, port: int, width: int = 800, height: int = 500, on_page=None):
    """A page on the planner at ``port``, returned once the viser client has connected."""
    page = browser.new_page(viewport={"width": width, "height": height})
    page.set_default_timeout(ACTION_TIMEOUT_MS)
    if on_page is not None:
        on_page(page)
    page.goto(f"http://127.0.0.1:{port}")
    page.wait_for_function(CONNECTED, timeout=60000)
    return page


def next_frames(page, n: int = 2) -> None:
    """Wait until the page has rendered ``n`` more frames."""
    page.evaluate(
        "(n) => new Promise(done => { const f = k => k ? requestAnimationFrame(() => f(k - 1))"
        " : done(); f(n); })",
        n,
    )
