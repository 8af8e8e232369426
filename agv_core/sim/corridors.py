"""Corridor fields: a straight road, an S-bend and a 90 deg corner between boundary walls.

A corridor is a centreline of free width ``free_width`` between two walls, each a thin strip
(``wall`` wide) just outside the free width, cut into tiles of at most ``tile`` metres along the
centreline, as ``agv import commonroad`` turns a road's outline into obstacles. The truck's
planning point (its front axle centre) starts on the first straight heading along it, at
``start_gap`` from the inner face of the right-hand wall (the roads-notes case: 1.75 m, the
processor's erosion distance, so the start lies on the eroded boundary), or on the centreline if
the corridor is narrower than twice that. The goal is the centreline's end, passed along it.

Kinds (``CorridorSpec.kind``), all starting along +x from (0, 0) on the centreline:

- ``straight``: ``length`` metres straight on;
- ``s_bend``: ``lead`` metres straight, a shift of ``shift`` metres to the left along two
  opposite arcs of centreline radius ``radius``, then straight to ``length`` metres in all;
- ``corner``: ``lead`` metres straight, a left turn of 90 deg on a centreline arc of
  ``radius``, then straight to ``length`` metres in all.

``footprint`` is the planner's footprint the scenario asks for (its ``[planner] footprint``):
``"point"``, the paper's front axle point with its margin (the scenario leaves the planner's
default), or ``"body"``, circles that cover the truck's body (``agv_core.planning.footprint``).

Everything comes from the spec's numbers alone: the same spec gives the same scenario.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from typing import Literal

import numpy as np
import shapely
from shapely.geometry import LineString, Polygon
from shapely.ops import substring

from agv_core.planning.footprint import FOOTPRINTS
from agv_core.sim.scenario import Goal, Obstacle, Scenario, Start, dumps, parse

Kind = Literal["straight", "s_bend", "corner"]
KINDS: tuple[Kind, ...] = ("straight", "s_bend", "corner")
ARC_STEP_DEG = 3.0  # the arcs are polylines with a vertex at least every 3 deg
DECIMALS = 4  # coordinates in 0.1 mm


@dataclass(frozen=True)
class CorridorSpec:
    """One corridor field (lengths in m, speeds in m/s).

    - ``kind``: ``straight``, ``s_bend`` or ``corner`` (module docstring);
    - ``free_width``: between the walls' inner faces;
    - ``length``: of the centreline, from the start to the goal;
    - ``lead``: the straight before the bend or the corner;
    - ``radius``: the bend's or the corner's centreline radius;
    - ``shift``: the S-bend's lateral shift;
    - ``start_gap``: the planning point's distance from the right-hand wall at the start;
    - ``start_speed``: the truck's start speed; ``U_threshold`` stays start speed + 1 m/s;
    - ``behind``: how far the walls reach behind the start;
    - ``wall``, ``tile``: the strips' width and longest piece (as the CommonRoad importer);
    - ``goal_tolerance``: the goal's reach radius (None: half the free width);
    - ``max_time``: the run's time limit (None: 3 x length / start_speed + 10 s);
    - ``footprint``: the planner's footprint, ``"point"`` or ``"body"`` (module docstring).
    """

    kind: Kind = "straight"
    free_width: float = 5.0
    length: float = 80.0
    lead: float = 25.0
    radius: float = 30.0
    shift: float = 6.0
    start_gap: float = 1.75
    start_speed: float = 10.0
    behind: float = 10.0
    wall: float = 0.3
    tile: float = 40.0
    goal_tolerance: float | None = None
    max_time: float | None = None
    footprint: str = "point"

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ValueError(f"CorridorSpec.kind: one of {KINDS}, got {self.kind!r}")
        if self.footprint not in FOOTPRINTS:
            raise ValueError(f"CorridorSpec.footprint: one of {FOOTPRINTS}, got {self.footprint!r}")
        for name in ("free_width", "length", "radius", "start_speed", "wall", "tile"):
            value = getattr(self, name)
            if not math.isfinite(value) or value <= 0.0:
                raise ValueError(f"CorridorSpec.{name}: must be a finite number > 0, got {value}")
        for name in ("lead", "shift", "start_gap", "behind"):
            value = getattr(self, name)
            if not math.isfinite(value) or value < 0.0:
                raise ValueError(f"CorridorSpec.{name}: must be a finite number >= 0, got {value}")
        if self.radius <= self.free_width / 2.0 + self.wall:
            raise ValueError("CorridorSpec.radius: the inner wall needs a radius > 0")
        if self.kind == "s_bend" and self.shift > 2.0 * self.radius:
            raise ValueError("CorridorSpec.shift: at most twice the radius")
        if self.kind != "straight" and self.lead + self._bend_length() >= self.length:
            raise ValueError("CorridorSpec.length: must exceed lead plus the bend")

    def _bend_length(self) -> float:
        if self.kind == "corner":
            return 0.5 * math.pi * self.radius
        if self.kind == "s_bend":
            return 2.0 * self.radius * self._s_angle()
        return 0.0

    def _s_angle(self) -> float:
        """Each S-bend arc's turn: two opposite arcs of radius R shift by 2 R (1 - cos a)."""
        return math.acos(1.0 - self.shift / (2.0 * self.radius))

    @property
    def name(self) -> str:
        body = "_body" if self.footprint == "body" else ""
        return f"corridor_{self.kind}_w{self.free_width:g}_v{self.start_speed:g}{body}"


def _arc(start: np.ndarray, heading: float, radius: float, turn: float) -> np.ndarray:
    """Points of an arc from ``start`` along ``heading``, turning ``turn`` rad (> 0: left)."""
    n = max(2, math.ceil(abs(math.degrees(turn)) / ARC_STEP_DEG))
    side = math.copysign(1.0, turn)
    centre = start + side * radius * np.array([-math.sin(heading), math.cos(heading)])
    a = heading - side * 0.5 * math.pi + np.linspace(0.0, turn, n + 1)[1:]
    return centre + radius * np.column_stack([np.cos(a), np.sin(a)])


def centreline(spec: CorridorSpec) -> np.ndarray:
    """The corridor's centreline from ``behind`` metres before the start to the goal (n, 2)."""
    points = [np.array([-spec.behind, 0.0]), np.array([0.0, 0.0])]
    heading = 0.0
    if spec.kind != "straight":
        points.append(np.array([spec.lead, 0.0]))
        turns = [0.5 * math.pi] if spec.kind == "corner" else [spec._s_angle(), -spec._s_angle()]
        for turn in turns:
            arc = _arc(points[-1], heading, spec.radius, turn)
            points.extend(arc)
            heading += turn
    rest = spec.length - spec.lead - spec._bend_length() if spec.kind != "straight" else spec.length
    points.append(points[-1] + rest * np.array([math.cos(heading), math.sin(heading)]))
    return np.array(points)


def _strip(line: LineString, inner: float, outer: float) -> Polygon:
    """The band between the offset curves at ``inner`` and ``outer`` (> 0: left)."""
    a = np.asarray(line.offset_curve(inner, join_style="mitre").coords)
    b = np.asarray(line.offset_curve(outer, join_style="mitre").coords)
    return Polygon(np.vstack([a, b[::-1]]))


def walls(spec: CorridorSpec) -> list[Polygon]:
    """The wall strips, right then left on each tile of at most ``tile`` metres."""
    line = LineString(centreline(spec))
    half = 0.5 * spec.free_width
    n = max(1, math.ceil(line.length / spec.tile))
    cuts = np.linspace(0.0, line.length, n + 1)
    out = []
    for s0, s1 in itertools.pairwise(cuts.tolist()):
        piece = substring(line, s0, s1)
        for inner, outer in ((-half, -half - spec.wall), (half, half + spec.wall)):
            strip = shapely.set_precision(_strip(piece, inner, outer), 10.0**-DECIMALS)
            out.append(strip.normalize())
    return out


def start_offset(spec: CorridorSpec) -> float:
    """The start's lateral offset from the centreline (> 0: left): ``start_gap`` from the
    right-hand wall, or 0 if the corridor is narrower than twice that."""
    return min(spec.start_gap - 0.5 * spec.free_width, 0.0)


def make_corridor(spec: CorridorSpec) -> Scenario:
    """The scenario of ``spec`` (checked as a scenario file is)."""
    line = centreline(spec)
    end, before = line[-1], line[-2]
    approach = math.degrees(math.atan2(*(end - before)[::-1]))
    tolerance = spec.goal_tolerance if spec.goal_tolerance is not None else 0.5 * spec.free_width
    max_time = spec.max_time
    if max_time is None:
        max_time = round(3.0 * spec.length / spec.start_speed + 10.0, 1)
    obstacles = tuple(
        Obstacle(vertices=tuple(map(tuple, np.asarray(w.exterior.coords)[:-1].tolist())))
        for w in walls(spec)
    )
    scenario = Scenario(
        name=spec.name,
        start=Start(0.0, round(start_offset(spec), DECIMALS), 0.0, float(spec.start_speed)),
        goal=Goal(
            round(float(end[0]), DECIMALS),
            round(float(end[1]), DECIMALS),
            approach_deg=approach,
            tolerance=tolerance,
        ),
        obstacles=obstacles,
        max_time=max_time,
        planner=(("footprint", "body"),) if spec.footprint == "body" else (),
    )
    return parse(dumps(scenario), spec.name, spec.name)


__all__ = ["FOOTPRINTS", "KINDS", "CorridorSpec", "centreline", "make_corridor", "walls"]
