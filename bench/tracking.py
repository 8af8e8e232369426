"""What the motion tracker makes of random fields: standing objects taken for moving, moving
ones found, and how soon.

Straight passes along the corridor's centre line of `agv bench fields` fields at a constant
speed, one scan every 0.5 s (the replanning period), each scan folded into a ``Tracker``; a pass
ends before the sensor comes within 3 m of an obstacle, or after 12 scans. No planner runs: the
table is about the tracker alone, and the same on a rerun on any machine.

- ``standing``: fields of the default generator (every obstacle at rest) at density 2 and 4;
  a track counted as moving there is a false alarm.
- ``moving``: the ``--preset moving`` fields (half of the obstacles at 2-8 m/s); a track is
  the sighting of the true obstacle nearest to its centroid (within 5 m). For every moving
  obstacle seen in at least two scans: whether the tracker counted it as moving, after how many
  sightings, and its estimate's error against the true velocity when it did.

    .venv/bin/python bench/tracking.py [--fields 30] [--speed 15]
"""

from __future__ import annotations

import argparse
import math
from dataclasses import dataclass, field

import numpy as np
from shapely.geometry import Point

from agv_core.sensing.lidar import ObstacleSet, scan
from agv_core.sensing.tracking import Tracker, TrackingSettings
from agv_core.sim.fields import FieldSpec, make_field

DT = 0.5
MAX_SCANS = 12
CLEAR = 3.0  # [m] the pass ends before the sensor comes this close to an obstacle
MATCH = 5.0  # [m] a track is the sighting of the true obstacle within this of its centroid


@dataclass
class Tally:
    scans: int = 0
    measured: list[float] = field(default_factory=list)  # standing: estimated speeds
    false_moving: int = 0  # standing tracks counted as moving (scan by scan)
    seen_twice: int = 0  # moving obstacles seen in two scans or more
    found: int = 0  # of those, counted as moving at least once
    sightings: list[int] = field(default_factory=list)  # sightings until counted as moving
    errors: list[float] = field(default_factory=list)  # |estimate - truth| when counted [m/s]


def one_pass(spec: FieldSpec, speed: float, tally: Tally, settings: TrackingSettings) -> None:
    scenario = make_field(spec)
    world = scenario.world()
    tracker = Tracker(settings)
    sightings: dict[int, int] = {}
    counted: dict[int, int] = {}
    for k in range(MAX_SCANS):
        t = k * DT
        polygons = world.at(t).obstacles
        sensor = Point(speed * t, 0.0)
        if polygons and min(p.distance(sensor) for p in polygons) < CLEAR:
            break
        sensed = scan((sensor.x, 0.0, 0.0), ObstacleSet.from_polygons(polygons), scenario.lidar)
        tally.scans += 1
        for track in tracker.update(sensed, t):
            c = Point(track.centroid)
            nearest = min(range(len(polygons)), key=lambda i: polygons[i].distance(c))
            if polygons[nearest].distance(c) > MATCH:
                continue
            truth = scenario.obstacles[nearest].velocity
            moving = track.moving(settings)
            if truth == (0.0, 0.0):
                if track.velocity is not None:
                    tally.measured.append(math.hypot(*track.velocity))
                tally.false_moving += moving
                continue
            sightings[nearest] = sightings.get(nearest, 0) + 1
            if moving and nearest not in counted:
                counted[nearest] = sightings[nearest]
                v = track.velocity
                tally.errors.append(math.hypot(v[0] - truth[0], v[1] - truth[1]))
    tally.seen_twice += sum(1 for n in sightings.values() if n >= 2)
    tally.found += sum(1 for i in counted if sightings[i] >= 2)
    tally.sightings += [counted[i] for i in counted if sightings[i] >= 2]


def quantiles(values: list[float]) -> str:
    if not values:
        return "- / - / -"
    a = np.asarray(values)
    return f"{np.median(a):.2f} / {np.percentile(a, 95):.2f} / {a.max():.2f}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--fields", type=int, default=30, help="fields per kind (default: 30)")
    parser.add_argument("--speed", type=float, default=15.0, help="pass speed [m/s] (15)")
    args = parser.parse_args()
    settings = TrackingSettings()
    kinds = {
        "standing, density 2": {},
        "standing, density 4": {"density": 4.0},
        "moving preset": {"density": 4.0, "moving_share": 0.5, "moving_speed_min": 2.0,
                          "moving_speed_max": 8.0},
    }  # fmt: skip
    print(f"passes at {args.speed:g} m/s, {args.fields} fields each, seed 0\n")
    print("| fields | scans | standing estimates m/s p50 / p95 / max | standing counted as moving "
          "| moving seen twice | counted as moving | sightings until counted p50 / max "
          "| error when counted m/s p50 / p95 / max |")  # fmt: skip
    print("|---|---|---|---|---|---|---|---|")
    for name, overrides in kinds.items():
        tally = Tally()
        for i in range(args.fields):
            spec = FieldSpec(seed=0, index=i, start_speed=args.speed, **overrides)
            one_pass(spec, args.speed, tally, settings)
        counts = (
            f"{np.median(tally.sightings):.0f} / {max(tally.sightings)}" if tally.sightings else "-"
        )
        cells = (name, tally.scans, quantiles(tally.measured), tally.false_moving,
                 tally.seen_twice, tally.found, counts, quantiles(tally.errors))  # fmt: skip
        print("| " + " | ".join(str(c) for c in cells) + " |")


if __name__ == "__main__":
    main()
