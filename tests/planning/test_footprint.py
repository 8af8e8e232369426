"""The body footprint (``agv_core.planning.footprint``): circles that cover the truck's body,
each kept in a sub-region, against the paper's front axle point (Eq. 4, 22)."""

from dataclasses import replace

import casadi as ca
import numpy as np
import pytest
import shapely
from shapely.geometry import Point

from agv_core.planning import ConvexRegion, Goal, Planner, PlannerSettings, PlanningState
from agv_core.planning.footprint import body_circles, body_rows, centres
from agv_core.planning.halfplanes import local_padded_rows
from agv_core.planning.ocp import MultiPhaseOCP, OCPParameters, OCPShape
from agv_core.planning.transcription import NodeSolution
from agv_core.sim.scenario import ScenarioError, parse
from agv_core.sim.world import footprint
from agv_core.vehicle.params import VehicleParams
from agv_core.vehicle.planning_model import N_CONTROL, N_STATE
from tests.planning.conftest import NORTH, TEST_SETTINGS
from tests.planning.scenario_text import with_planner

P = VehicleParams()  # 4.6 m long, 2.2 m wide, 0.9 m of it ahead of the front axle
BODY = replace(TEST_SETTINGS, footprint="body")


def test_three_circles_cover_the_body_rectangle():
    c = body_circles(P, 3)
    # Thirds of the 4.6 m body from 0.9 m ahead to 3.7 m behind the front axle: centres at
    # 0.9 - 4.6/6 = 0.1333, 0.9 - 2.3 = -1.4 and 0.9 - 5 * 4.6/6 = -2.9333; the radius reaches
    # a third's corner, sqrt((4.6/6)^2 + 1.1^2) = 1.3408.
    np.testing.assert_allclose(c.offsets, [0.13333, -1.4, -2.93333], atol=1e-5)
    assert c.radius == pytest.approx(1.34081, abs=1e-5)
    assert c.excess == pytest.approx(1.34081 - 1.1, abs=1e-5)
    # Heading north (90 deg) from (10, 20) the centres lie straight ahead and behind.
    xy = centres(np.array([10.0]), np.array([20.0]), np.array([NORTH]), c.offsets)[:, 0]
    np.testing.assert_allclose(xy, [[10.0, 20.13333], [10.0, 18.6], [10.0, 17.06667]], atol=1e-5)
    # Any pose: the discs cover the footprint rectangle of sim/world.py.
    for x, y, psi in ((3.0, -2.0, 0.3), (-7.0, 5.0, 2.5)):
        body = footprint(x, y, psi, P)
        xy = centres(np.array([x]), np.array([y]), np.array([psi]), c.offsets)[:, 0]
        discs = shapely.union_all([Point(p).buffer(c.radius + 1e-3, 256) for p in xy])
        assert body.difference(discs).area < 1e-9


def test_two_circles_are_larger():
    c = body_circles(P, 2)
    np.testing.assert_allclose(c.offsets, [0.9 - 1.15, 0.9 - 3.45])
    assert c.radius == pytest.approx(np.hypot(1.15, 1.1))


def _rows_at(shape: OCPShape, regions: list[ConvexRegion], pose: tuple[float, float, float]):
    """The region rows ("region", and "body" for the body) of an NLP whose every node but the
    start sits at ``pose`` with zero slack; the start at the origin heading north."""
    ocp = MultiPhaseOCP(shape, P)
    rows = local_padded_rows(regions, (0.0, 0.0), shape.n_lines)
    xi0 = np.zeros(N_STATE)
    xi0[2], xi0[3] = NORTH, 5.0
    X = np.tile(xi0[:, None], (1, shape.n_nodes))
    X[:3, 1:] = np.array(pose)[:, None]
    nodes = NodeSolution(
        X, np.zeros((N_CONTROL, shape.n_phases * shape.n_col)), np.ones(shape.n_phases),
        np.zeros(shape.n_nodes - 1),
    )  # fmt: skip
    body = None
    if shape.circles:
        circles = body_circles(P, len(shape.circles))
        body = body_rows(rows, X, shape.n_col, circles)
    params = OCPParameters(xi0, np.array([0.0, 100.0]), NORTH, rows, BODY.weights, 20.0, 100.0,
                           body_rows=body)  # fmt: skip
    g = ca.Function("g", [ocp.nlp["x"], ocp.nlp["p"]], [ocp.nlp["g"]])
    values = np.asarray(g(ocp.pack(nodes), params.vector())).ravel()
    names = ("region", "body") if shape.circles else ("region",)
    return {name: values[ocp.rows(name)] for name in names}


def test_a_pose_with_its_rear_out_of_the_strip_is_refused_by_the_body_only():
    """A strip |x| <= 1 running north. The front axle point at (0.9, 30) heading east lies in
    it, 0.1 m from its edge; the rear circle's centre 2.9333 m behind it, at x = -2.0333,
    lies 1.0333 m outside, the middle one (x = -0.5) inside, the front one (x = 1.0333)
    0.0333 m outside."""
    strip = ConvexRegion.from_rows([(1, 0, 1.0), (-1, 0, 1.0), (0, -1, 5.0)], "opening")
    pose = (0.9, 30.0, 0.0)
    point = _rows_at(OCPShape(1, 1, 3, 4), [strip], pose)
    assert np.max(point["region"]) == pytest.approx(-0.1, abs=1e-9)  # held: 0.9 - 1
    offsets = body_circles(P, 3).offsets
    body = _rows_at(OCPShape(1, 1, 3, 4, offsets), [strip], pose)
    assert np.max(body["region"]) == pytest.approx(0.9 + 0.13333 - 1.0, abs=1e-5)
    # refused; 30 m ahead of the start line the let-off is 5 (sqrt(30^2 + 0.02^2) - 30) = 3e-5
    assert np.max(body["body"]) == pytest.approx(2.93333 - 0.9 - 1.0, abs=1e-4)
    # Behind the start line (y = 0) the rows are let off: turned 0.5 rad left at (0, 1), the
    # rear centre (2.9333 sin 0.5, 1 - 2.9333 cos 0.5) = (1.406, -1.574) is 0.406 m outside
    # the strip but 1.574 m behind the line, where the body stood at the start.
    turned = _rows_at(OCPShape(1, 1, 3, 4, offsets), [strip], (0.0, 1.0, NORTH + 0.5))
    assert np.max(turned["body"]) < 0.0
    # The same pose heading north keeps every circle in the strip.
    north = _rows_at(OCPShape(1, 1, 3, 4, offsets), [strip], (0.9, 30.0, NORTH))
    assert np.max(north["region"]) <= 0.0 and np.max(north["body"]) <= 0.0


def tight_corner() -> tuple[ConvexRegion, ConvexRegion]:
    """Front axle points kept in |x| <= 2 going north up to y = 30, then in 26 <= y <= 30
    going east: a 90 deg left turn of a band 4 m wide (a road of 4 m + twice the margin)."""
    north = ConvexRegion.from_rows([(1, 0, 2.0), (-1, 0, 2.0), (0, -1, 5.0), (0, 1, 30.0)])
    east = ConvexRegion.from_rows([(0, -1, -26.0), (0, 1, 30.0), (-1, 0, 2.0), (1, 0, 150.0)])
    return north, east


def _corner_plan(cache, settings: PlannerSettings):
    planner = Planner(settings, cache=cache)
    regions = list(tight_corner())
    state = PlanningState.first(0.0, 0.0, NORTH, 5.0)
    plan = planner.plan(state, [regions], Goal(150.0, 28.0, approach_deg=0.0))
    return plan.candidates[0], regions


def _outside(candidate, regions, reach: float) -> float:
    """Largest area [m^2] of a node's footprint rectangle farther than ``reach`` from the
    union of the sub-regions."""
    allowed = shapely.union_all([shapely.Polygon(_vertices(r)) for r in regions]).buffer(reach)
    X = candidate.solution.nodes.X
    return max(footprint(x, y, psi, P).difference(allowed).area for x, y, psi in X[:3].T)


def _vertices(region: ConvexRegion) -> np.ndarray:
    """Vertices of a bounded region given by 4 rows (intersections kept inside all rows)."""
    rows = np.column_stack((region.A, region.B, region.C))
    out = []
    for i in range(len(rows)):
        for j in range(i + 1, len(rows)):
            M = rows[[i, j], :2]
            if abs(np.linalg.det(M)) < 1e-12:
                continue
            p = np.linalg.solve(M, rows[[i, j], 2])
            if np.all(rows[:, :2] @ p <= rows[:, 2] + 1e-9):
                out.append(p)
    out = np.array(out)
    centre = out.mean(axis=0)
    return out[np.argsort(np.arctan2(*(out - centre).T[::-1]))]


def test_a_body_plan_keeps_every_node_footprint_within_the_circle_reach(cache):
    """Each circle centre in a sub-region puts its disc, and so its share of the body, within
    the circle's radius of the sub-regions' union: the body keeps margin - r of clearance."""
    c, regions = _corner_plan(cache, BODY)
    assert c.success, c.status
    assert c.max_violation <= 1e-3
    r = body_circles(P, 3).radius
    assert _outside(c, regions, r + 1e-3) < 1e-6
    # It turns east: the end lies in the east band.
    end = c.solution.nodes.X[:2, -1]
    assert end[0] > 20.0 and 26.0 - 1e-3 <= end[1] <= 30.0 + 1e-3


def test_a_point_plan_lets_the_rear_swing_beyond_what_the_margin_covers(cache):
    """The paper's point keeps the front axle within the sub-regions, which the margin widens
    by half the truck's width only: in the same turn the point's plan takes the corner so
    tightly that its body leaves that cover (the rear and the front corners swing out)."""
    c, regions = _corner_plan(cache, TEST_SETTINGS)
    assert c.success, c.status
    assert _outside(c, regions, P.width / 2 + 1e-3) > 0.01


def test_fatrop_solves_the_body_footprint_as_ipopt_does(cache):
    """The rear circles' rows are staged with their nodes: FATROP reaches IPOPT's optimum."""
    plans = [_corner_plan(cache, replace(BODY, solver=solver))[0] for solver in ("ipopt", "fatrop")]
    ipopt, fatrop = plans
    assert ipopt.success and fatrop.success, (ipopt.status, fatrop.status)
    assert fatrop.cost == pytest.approx(ipopt.cost, rel=1e-3)


def test_the_footprint_setting_is_validated_by_name():
    assert PlannerSettings().footprint == "point"  # the paper's planner by default
    assert PlannerSettings(footprint="body").footprint == "body"
    with pytest.raises(ValueError, match=r"footprint must be 'point' or 'body', got 'circle'"):
        PlannerSettings(footprint="circle")
    with pytest.raises(ValueError, match=r"body_circles must be an integer >= 1"):
        PlannerSettings(body_circles=0)


def test_a_scenario_file_selects_the_footprint_and_refuses_an_unknown_one():
    assert parse(with_planner("footprint", '"body"')).planner_settings().footprint == "body"
    with pytest.raises(ScenarioError, match=r"planner.*footprint.*'point' or 'body'.*'disc'"):
        parse(with_planner("footprint", '"disc"'))
