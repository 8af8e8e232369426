"""How much LIDAR noise the safety margin absorbs, and what noise does to the closed loop.

Part 1 (geometry): scans of a scenario's field from poses spread over it (heading north, each
at least 3 m from every obstacle), with range noise and dropped returns; the region processor
(after ``fill_dropouts``) makes the safe region, and the bench measures how close its
sub-regions come to the true obstacles in the LIDAR's field of view (what it cannot see it
cannot keep clear of). The planner keeps the truck's point inside the sub-regions, so its
body clears the obstacles while that distance is at least half the truck's width; the table
gives the smallest distance over all scans minus that half width ("left of the buffer"; the
0.5 m buffer is for tracking error).

Part 2 (closed loop): ``agv simulate``'s loop on both paper scenarios, variable speed, per
noise level: outcome, time, smallest clearance of the body, fallbacks.

    .venv/bin/python bench/lidar_noise.py [--scans 40] [--no-loop]
"""

from __future__ import annotations

import argparse
from dataclasses import replace
from pathlib import Path

import numpy as np
from shapely.geometry import Point, Polygon
from shapely.ops import unary_union

from agv_core.regions.processor import process
from agv_core.sensing.dropout import fill_dropouts
from agv_core.sensing.lidar import ObstacleSet, scan
from agv_core.sim.closed_loop import Simulation
from agv_core.sim.scenario import load
from agv_core.sim.truck import vehicle_region_settings
from agv_core.vehicle.params import VehicleParams

SCENARIOS = Path(__file__).resolve().parent.parent / "assets" / "scenarios"
LEVELS = ((0.0, 0.0), (0.05, 0.0), (0.1, 0.0), (0.2, 0.0), (0.3, 0.0), (0.5, 0.0), (1.0, 0.0),
          (0.0, 0.05), (0.0, 0.2), (0.05, 0.05), (0.1, 0.2))  # fmt: skip


def _poses(scenario, union, count: int) -> list[tuple[float, float, float]]:
    """``count`` poses heading north on a grid between the start and the goal, clear of the
    obstacles by 3 m (the same poses at every noise level)."""
    s, g = scenario.start, scenario.goal
    rng = np.random.default_rng(0)
    poses: list[tuple[float, float, float]] = []
    while len(poses) < count:
        x = s.x + rng.uniform(-40.0, 40.0)
        y = rng.uniform(s.y, g.y)
        if union.distance(Point(x, y)) >= 3.0:
            poses.append((x, y, np.pi / 2))
    return poses


def _field_of_view(pose: tuple[float, float, float], reach: float) -> Polygon:
    """The half disk ahead of the sensor: what a 180 deg LIDAR can see of the obstacles."""
    x, y, heading = pose
    angles = heading + np.linspace(-np.pi / 2, np.pi / 2, 91)
    arc = [(x + reach * np.cos(a), y + reach * np.sin(a)) for a in angles]
    return Polygon([(x, y), *arc])


def closest_approach(name: str, noise_std: float, dropout: float, scans: int) -> float:
    """Smallest distance (m) from the sub-regions to the true obstacles over ``scans`` scans."""
    scenario = load(SCENARIOS / f"{name}.toml")
    lidar = replace(scenario.lidar, noise_std=noise_std, dropout=dropout, seed=3)
    settings = vehicle_region_settings(VehicleParams())
    obstacles = scenario.world().obstacles
    union = unary_union(obstacles)
    field = ObstacleSet.from_polygons(obstacles)
    poses = _poses(scenario, union, scans)
    nearest = np.inf
    for k, pose in enumerate(poses):
        sensed = scan(pose, field, lidar, index=k)
        if lidar.dropout > 0.0:
            sensed = fill_dropouts(sensed, 2.0 * settings.margin)
        region = process(sensed, settings, goal=(scenario.goal.x, scenario.goal.y), speed=0.0)
        ahead = _field_of_view(pose, lidar.range).intersection(union)
        if ahead.is_empty:
            continue
        for sub in region.sub_regions:
            nearest = min(nearest, Polygon(sub.vertices).distance(ahead))
    return float(nearest)


def geometry_table(scans: int) -> None:
    half_width = VehicleParams().width / 2.0
    print(f"## Safe region against the true obstacles ({scans} scans per row)\n")
    print("| noise_std (m) | dropout | paper_s1: left of the buffer (m) | paper_s2 (m) |")
    print("|---|---|---|---|")
    for noise_std, dropout in LEVELS:
        left = [closest_approach(n, noise_std, dropout, scans) - half_width for n in
                ("paper_s1", "paper_s2")]  # fmt: skip
        print(f"| {noise_std:g} | {dropout:g} | {left[0]:.3f} | {left[1]:.3f} |")
    print()


def loop_table() -> None:
    print("## Closed loop, variable speed\n")
    print("| scenario | noise_std (m) | dropout | outcome | time (s) | clearance (m) | fallbacks |")
    print("|---|---|---|---|---|---|---|")
    for name in ("paper_s1", "paper_s2"):
        base = load(SCENARIOS / f"{name}.toml")
        for noise_std, dropout in LEVELS:
            lidar = replace(base.lidar, noise_std=noise_std, dropout=dropout, seed=1)
            s = Simulation(replace(base, lidar=lidar), mode="variable").run()
            print(
                f"| {name} | {noise_std:g} | {dropout:g} | {s['outcome']} | "
                f"{s['sim_time_s']:.2f} | {s['min_clearance_m']:.2f} | {s['fallbacks']} |"
            )
    print()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--scans", type=int, default=40, help="scans per row of part 1")
    parser.add_argument("--no-loop", action="store_true", help="part 1 only")
    args = parser.parse_args()
    geometry_table(args.scans)
    if not args.no_loop:
        loop_table()


if __name__ == "__main__":
    main()
