"""Draw what the LIDAR data processor does (docs/regions.md): scan, lines, margin, sub-regions.

Usage: python scripts/plot_regions.py [OUTDIR]   (default docs/img)
"""

from __future__ import annotations

import itertools
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import shapely
import shapely.ops
from matplotlib.patches import Polygon as PolygonPatch
from shapely.geometry import LineString, Point, Polygon

from agv_core.regions import SafeRegion, process
from agv_core.sensing import box, circle, polygon, scan
from agv_core.sim.truck import vehicle_region_settings
from agv_core.vehicle.params import VehicleParams

SEQUENCE_COLOURS = ("tab:red", "tab:purple", "tab:brown")


def field_three_obstacles() -> tuple[
    list[Polygon], tuple[float, float, float], tuple[float, float]
]:
    """Three obstacles ahead of a truck heading north, as in paper Fig. 2."""
    obstacles = [
        box((0.0, 58.5), 31.2, 6.0, 0.1),
        circle((-39.0, 80.6), 9.1),
        polygon([(28.6, 91.0), (52.0, 85.8), (59.8, 104.0), (39.0, 114.4)]),
    ]
    return obstacles, (0.0, 0.0, np.pi / 2), (25.0, 150.0)


def field_cluttered() -> tuple[list[Polygon], tuple[float, float, float], tuple[float, float]]:
    """A concave U, overlapping boxes, circles and an obstacle crossing the range, any heading."""
    x0, y0, heading = 350.0, 120.0, np.deg2rad(70.0)
    local = [
        polygon([(30, -12), (42, -12), (42, 14), (30, 14), (30, 10), (38, 10), (38, -8), (30, -8)]),
        box((55, 30), 14, 4, 0.6),
        box((60, 35), 12, 4, -0.4),
        circle((25, 25), 4),
        circle((70, -30), 6),
        circle((15, -25), 3),
        polygon([(60, 55), (75, 50), (80, 62)]),
        box((66, -72), 34, 4, -0.2),
    ]
    rot = np.array([[np.cos(heading), -np.sin(heading)], [np.sin(heading), np.cos(heading)]])
    moved = [shapely.affinity.affine_transform(p, [*rot.ravel(), x0, y0]) for p in local]
    goal = (x0 + 150 * np.cos(heading + 0.3), y0 + 150 * np.sin(heading + 0.3))
    return moved, (x0, y0, heading), goal


def sequence_path(
    region: SafeRegion, indices: tuple[int, ...], pose: tuple[float, float, float]
) -> list[tuple[float, float]]:
    """Sensor, a crossing point on each shared edge along the sequence, the last centroid.

    Each crossing is the point of the shared edge nearest to the line from the previous point to
    the last centroid, which draws the sequence as a taut string through the sub-regions.
    """
    points = [tuple(pose[:2])]
    end = Point(region.sub_regions[indices[-1]].centroid)
    polys = [Polygon(region.sub_regions[i].vertices) for i in indices]
    for a, b in itertools.pairwise(polys):
        shared = b.boundary.intersection(a.buffer(1e-6))
        crossing = shapely.ops.nearest_points(shared, LineString([points[-1], end]))[0]
        points.append(tuple(crossing.coords[0]))
    points.append(tuple(end.coords[0]))
    return points


def draw(
    ax: plt.Axes,
    obstacles: list[Polygon],
    pose: tuple[float, float, float],
    region: SafeRegion,
    scan_points: np.ndarray,
    hits: np.ndarray,
    goal: tuple[float, float],
) -> None:
    for obs in obstacles:
        ax.add_patch(
            PolygonPatch(
                np.asarray(obs.exterior.coords), closed=True, fc="0.55", ec="0.3", lw=0.8, zorder=1
            )
        )
    for sub in region.sub_regions:
        if sub.kind == "opening":
            colour = "tab:green" if sub.feasible else "tab:orange"
        else:
            colour = "tab:blue"
        ax.add_patch(
            PolygonPatch(
                sub.vertices, closed=True, fc=colour, ec="white", lw=0.5, alpha=0.35, zorder=2
            )
        )
        ax.text(*sub.centroid, str(sub.index), fontsize=5, ha="center", va="center", zorder=6)
    for ring in region.margin_lines:
        ax.plot(*ring.T, color="k", lw=0.8, ls="--", zorder=3)
    ax.plot(*scan_points[hits].T, ".", ms=1.5, color="tab:red", zorder=4)
    for line in region.lines:
        ax.plot(*line.T, "-", color="gold", lw=2.0, zorder=4)
    for seq, colour in zip(region.sequences, SEQUENCE_COLOURS, strict=False):
        for i in seq.indices:
            ax.add_patch(
                PolygonPatch(
                    region.sub_regions[i].vertices,
                    closed=True,
                    fill=False,
                    ec=colour,
                    lw=1.0,
                    zorder=4,
                )
            )
        path = np.array(sequence_path(region, seq.indices, pose))
        ax.plot(
            *path.T,
            "-o",
            color=colour,
            lw=1.8,
            ms=3,
            zorder=5,
            label=f"{' -> '.join(map(str, seq.indices))} (score {seq.score:.2f})",
        )
    ax.plot(*pose[:2], "k^", ms=7, zorder=6)
    ax.arrow(
        pose[0], pose[1], 8 * np.cos(pose[2]), 8 * np.sin(pose[2]), width=0.8, color="k", zorder=6
    )
    ax.plot(*goal, "k*", ms=10, zorder=6)
    ax.set_aspect("equal")
    ax.legend(loc="lower left", fontsize=7, title="sequences", title_fontsize=7)


FIELDS = {"three": (field_three_obstacles, 20.0), "cluttered": (field_cluttered, 12.0)}


def plot_field(name: str, outdir: Path) -> Path:
    make, speed = FIELDS[name]
    obstacles, pose, goal = make()
    settings = vehicle_region_settings(VehicleParams())
    s = scan(pose, obstacles)
    region = process(s, settings, goal=goal, speed=speed)
    fig, ax = plt.subplots(figsize=(9, 7.5), dpi=130)
    draw(ax, obstacles, pose, region, s.points, s.hit, goal)
    pts = np.vstack([*region.margin_lines, [pose[:2]], [goal]])
    lo, hi = pts.min(axis=0) - 8.0, pts.max(axis=0) + 8.0
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_title(
        f"{name}: {len(region.sub_regions)} sub-regions (blue triangle, green feasible opening, "
        f"orange infeasible opening)\nmargin {region.margin:.1f} m, turning radius "
        f"{region.turning_radius:.0f} m at {speed:.0f} m/s; red dots: returns, gold: simplified "
        "lines, dashed: margin; star: goal",
        fontsize=8,
    )
    out = outdir / f"regions_{name}.png"
    fig.tight_layout()
    fig.savefig(out)
    plt.close(fig)
    return out


def main(argv: list[str]) -> None:
    outdir = (
        Path(argv[1]) if len(argv) > 1 else Path(__file__).resolve().parents[1] / "docs" / "img"
    )
    outdir.mkdir(parents=True, exist_ok=True)
    for name in ("three", "cluttered"):
        print(plot_field(name, outdir))


if __name__ == "__main__":
    main(sys.argv)
