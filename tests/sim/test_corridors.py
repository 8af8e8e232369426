"""Corridor fields (``agv_core.sim.corridors``): their geometry, from the spec's numbers."""

import math

import numpy as np
import pytest
import shapely
from shapely.geometry import LineString, Point

from agv_core.planning.footprint import FOOTPRINTS
from agv_core.sim.corridors import KINDS, CorridorSpec, centreline, make_corridor, walls
from agv_core.sim.scenario import dumps
from agv_core.sim.world import footprint
from agv_core.vehicle.params import VehicleParams


def _expected_end(spec: CorridorSpec) -> tuple[float, float, float]:
    """The centreline's end and heading from the kind's construction (module docstring)."""
    R, lead, rest = spec.radius, spec.lead, spec.length
    if spec.kind == "straight":
        return rest, 0.0, 0.0
    if spec.kind == "corner":
        return lead + R, R + (rest - lead - 0.5 * math.pi * R), 90.0
    a = math.acos(1.0 - spec.shift / (2.0 * R))  # each arc's turn: 2 R (1 - cos a) = shift
    return lead + 2.0 * R * math.sin(a) + (rest - lead - 2.0 * R * a), spec.shift, 0.0


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("width", [3.6, 5.0, 8.0])
def test_the_walls_leave_the_free_width_along_the_whole_centreline(kind, width):
    spec = CorridorSpec(kind=kind, free_width=width)
    line = LineString(centreline(spec))
    pieces = walls(spec)
    union = shapely.union_all(pieces)
    samples = [line.interpolate(s) for s in np.linspace(0.0, line.length, 400)]
    gaps = shapely.distance(union, samples)
    # the polylines of the arcs (a vertex every 3 deg) cut their chords by R (1 - cos 1.5 deg)
    sagitta = (spec.radius + width / 2.0) * (1.0 - math.cos(math.radians(1.5)))
    assert gaps.min() >= width / 2.0 - sagitta - 2e-4
    assert gaps.max() <= width / 2.0 + 2e-4
    # both sides are walled: a step of half the width plus half a wall to each side hits one
    for s in np.linspace(1.0, line.length - 1.0, 25):
        p, q = line.interpolate(s), line.interpolate(s + 0.01)
        t = np.array([q.x - p.x, q.y - p.y]) / math.hypot(q.x - p.x, q.y - p.y)
        n = np.array([-t[1], t[0]])
        for side in (1.0, -1.0):
            probe = Point(*(np.array([p.x, p.y]) + side * (width / 2.0 + spec.wall / 2.0) * n))
            assert union.distance(probe) < 0.05


@pytest.mark.parametrize("kind", KINDS)
def test_the_walls_are_thin_strips_cut_into_tiles(kind):
    spec = CorridorSpec(kind=kind, free_width=4.0)
    pieces = walls(spec)
    line = LineString(centreline(spec))
    assert len(pieces) == 2 * math.ceil(line.length / spec.tile)
    for piece in pieces:
        assert piece.is_valid
        # a strip of width w and length l has area w l; its length along the centreline <= tile
        assert piece.area <= spec.wall * (spec.tile * (1 + (2.0 + spec.free_width) / spec.radius))
        assert piece.area >= 0.5 * spec.wall * line.length / len(pieces) * 2


@pytest.mark.parametrize("kind", KINDS)
def test_start_beside_the_right_wall_and_goal_at_the_far_end(kind):
    spec = CorridorSpec(kind=kind, free_width=5.0, start_gap=1.75, start_speed=8.0)
    scenario = make_corridor(spec)
    s, g = scenario.start, scenario.goal
    assert (s.x, s.y, s.heading_deg, s.speed) == (0.0, -2.5 + 1.75, 0.0, 8.0)
    x, y, heading = _expected_end(spec)
    assert (g.x, g.y) == pytest.approx((x, y), abs=1e-3)
    assert g.approach_deg == pytest.approx(heading, abs=1e-6)
    assert g.tolerance == 2.5
    right = shapely.union_all([w for w in walls(spec) if w.centroid.y < 0.0 and w.bounds[0] < 1])
    assert right.distance(Point(s.x, s.y)) == pytest.approx(1.75, abs=1e-3)
    body = footprint(s.x, s.y, s.psi, VehicleParams())
    assert not scenario.world().colliding(body)


def test_a_corridor_narrower_than_twice_the_start_gap_starts_on_its_centreline():
    assert make_corridor(CorridorSpec(free_width=3.2, start_gap=1.75)).start.y == 0.0


def test_the_same_spec_gives_the_same_file_and_another_width_another():
    a, b = CorridorSpec(kind="s_bend", free_width=4.5), CorridorSpec(kind="s_bend", free_width=4.5)
    assert dumps(make_corridor(a)) == dumps(make_corridor(b))
    assert dumps(make_corridor(a)) != dumps(make_corridor(CorridorSpec(kind="s_bend")))


def test_a_body_spec_asks_the_planner_for_the_body_footprint():
    point, body = (make_corridor(CorridorSpec(kind="corner", footprint=f)) for f in FOOTPRINTS)
    assert point.planner_settings().footprint == "point"
    assert body.planner_settings().footprint == "body"
    assert body.name == point.name + "_body"
    assert body.obstacles == point.obstacles and body.start == point.start


@pytest.mark.parametrize(
    ("field", "value"),
    [("kind", "zigzag"), ("footprint", "circle"), ("free_width", 0.0), ("radius", 2.0),
     ("length", 30.0), ("shift", 70.0), ("start_gap", -1.0), ("free_width", math.nan)],
)  # fmt: skip
def test_bad_specs_are_refused_by_name(field, value):
    kind = "s_bend" if field in ("shift", "length") else "corner"
    with pytest.raises(ValueError, match=f"CorridorSpec.{field}"):
        CorridorSpec(**{"kind": kind, field: value})
