"""Take the README's screenshot of the web planner from the real page.

    python scripts/screenshot.py [--out docs/img/web_planner.png] [--seconds 6]

Starts the planner on the default scenario, lets it drive for a few simulated seconds, opens
the page in Debian's headless Chromium (chase camera, Legend open) and saves a screenshot
without the client's notifications.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from playwright.sync_api import sync_playwright

from agv_core.sim.scenario import load
from app.catalogue import DEFAULT_SCENARIO
from app.headless import launch, next_frames, open_planner
from app.server import PlannerApp


def main() -> None:
    parser = argparse.ArgumentParser(description="Screenshot the web planner.")
    parser.add_argument("--out", type=Path, default=Path("docs/img/web_planner.png"))
    parser.add_argument("--seconds", type=float, default=6.0, help="simulated seconds to drive")
    parser.add_argument("--scenario", type=Path, default=DEFAULT_SCENARIO)
    args = parser.parse_args()
    app = PlannerApp(load(args.scenario), port=0)
    app.start()
    while app.runner.view().t < args.seconds and app.runner.sim.outcome == "running":
        app.runner.step()
        cycle = app.runner.view().cycle
        while app.runner.view().cycle == cycle and app.runner.sim.outcome == "running":
            time.sleep(0.05)
    with sync_playwright() as p:
        browser = launch(p)
        page = open_planner(browser, app.port, 1280, 760)
        page.wait_for_function(
            "() => window.__viserMutable && '/truck' in window.__viserMutable.nodeRefFromName"
        )
        # The client's own notice about software WebGL (headless Chromium has no GPU) is about
        # the test machine, not the planner: hidden, with any other notification.
        page.add_style_tag(content=".mantine-Notifications-root { display: none !important; }")
        page.get_by_text("Legend", exact=True).click()  # show what the colours mean
        next_frames(page, 8)
        args.out.parent.mkdir(parents=True, exist_ok=True)
        page.screenshot(path=str(args.out))
        browser.close()
    app.stop()
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
