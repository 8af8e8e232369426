"""Soak the web planner: drive a field for a while with a headless browser attached.

    python bench/serve_soak.py [--minutes 10] [--scenario PATH] [--json PATH]

Prints the resident memory at the start (after a first whole run of the field has built the
solver shapes it needs) and at the end, and every minute in between, the scene
update rate, the real-time factor (simulated seconds per wall second while playing) and how
many errors were logged. When a run ends (goal, collision...) it is reset and played again.
Targets: RSS growth <= 10 %, update rate >= 10 Hz, no exception. It also prints the most
Timeline records held at once (bounded by ``timeline.MAX_RECORDS`` and restarted with every
run) and plays with Pause on events off.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

from playwright.sync_api import sync_playwright

from agv_core.sim.scenario import load
from app.catalogue import DEFAULT_SCENARIO
from app.headless import launch, open_planner
from app.server import PlannerApp
from app.timeline import MAX_RECORDS


def rss_mb() -> float:
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024.0
    return float("nan")


def main() -> None:
    parser = argparse.ArgumentParser(description="Soak the web planner with a browser attached.")
    parser.add_argument("--minutes", type=float, default=10.0)
    parser.add_argument("--scenario", type=Path, default=DEFAULT_SCENARIO)
    parser.add_argument("--json", type=Path)
    args = parser.parse_args()

    app = PlannerApp(load(args.scenario), port=0)
    errors = app.errors
    app.start()
    with sync_playwright() as p:
        browser = launch(p)
        open_planner(
            browser,
            app.port,
            640,
            400,
            on_page=lambda page: page.on("pageerror", lambda e: errors.append(f"page: {e}")),
        )
        app.panel.pause_on_events.value = False  # play on through fallbacks
        app.runner.play()
        # Warm-up: one whole run of the field, so that the solver shapes it needs are built.
        first = app.runner.sim
        while app.runner.sim is first:
            if first.outcome != "running":
                app.runner.reset(play=True)
            time.sleep(0.5)
        time.sleep(5.0)
        rss_start, updates_start, wall_start = rss_mb(), app.updates, time.perf_counter()
        next_report = wall_start + 60.0
        sim_seconds, last_t, resets, most_records = 0.0, app.runner.view().t, 0, 0
        end = wall_start + args.minutes * 60.0
        while time.perf_counter() < end:
            time.sleep(1.0)
            if time.perf_counter() >= next_report:
                minute = round((time.perf_counter() - wall_start) / 60.0)
                print(f"minute {minute:3d}: RSS {rss_mb():7.1f} MB", flush=True)
                next_report += 60.0
            view = app.runner.view()
            most_records = max(most_records, len(app.runner.records()))
            if view.t >= last_t:
                sim_seconds += view.t - last_t
            last_t = view.t
            if app.runner.sim.outcome != "running" and view.t >= app.runner.sim.t - 1e-9:
                old = app.runner.sim
                app.runner.reset(play=True)
                while app.runner.sim is old:
                    time.sleep(0.05)
                last_t, resets = 0.0, resets + 1
        wall = time.perf_counter() - wall_start
        result = {
            "minutes": args.minutes,
            "rss_start_mb": rss_start,
            "rss_end_mb": rss_mb(),
            "update_rate_hz": (app.updates - updates_start) / wall,
            "real_time_factor": sim_seconds / wall,
            "runs_restarted": resets,
            "errors": len(errors),
            "most_records_held": most_records,  # the Timeline's, at most timeline.MAX_RECORDS
            "records_bound": MAX_RECORDS,
        }
        browser.close()
    app.stop()
    result["rss_growth"] = result["rss_end_mb"] / result["rss_start_mb"] - 1.0
    for key, value in result.items():
        print(f"{key:<20}{value:12.3f}" if isinstance(value, float) else f"{key:<20}{value:>12}")
    for error in list(errors)[:10]:
        print("error:", error)
    if args.json:
        args.json.write_text(json.dumps(result, indent=2) + "\n")


if __name__ == "__main__":
    main()
