"""A sharp turn ahead (planning/turn.py) against hand-computed geometry: the truck heading north
up x = 0, the target on the cross road y = 0 to be passed heading east (phi_g = 0)."""

from __future__ import annotations

import math
from dataclasses import replace

import pytest

from agv_core.planning import turn
from agv_core.planning.plan import Goal
from agv_core.planning.settings import PlannerSettings
from agv_core.sim.scenario import ScenarioError, parse
from tests.planning.scenario_text import with_planner

NORTH = math.pi / 2
ON = PlannerSettings(U_turn=3.0, U_threshold=11.0)
EAST = Goal(30.0, 0.0, approach_deg=0.0)


def test_the_corner_is_where_the_heading_line_meets_the_approach_line():
    c = turn.corner(EAST, 0.0, -20.0, NORTH)
    assert c.before == pytest.approx(20.0)  # the corner is at the origin
    assert c.after == pytest.approx(30.0)
    assert c.angle == pytest.approx(-math.pi / 2)
    # the widest arc: tangent points 20 m from the corner on both lines, radius 20 / tan(45 deg)
    assert c.radius == pytest.approx(20.0)


def test_the_widest_arc_follows_the_nearer_tangent_point():
    c = turn.corner(Goal(8.0, 0.0, approach_deg=0.0), 0.0, -20.0, NORTH)
    assert c.radius == pytest.approx(8.0)  # the target 8 m past the corner
    # a 60 deg turn: tangent points 20 m from the corner, radius 20 / tan(30 deg)
    sixty = Goal(20.0 * math.cos(math.radians(30.0)), 20.0 * math.sin(math.radians(30.0)),
                 approach_deg=30.0)  # fmt: skip
    assert turn.corner(sixty, 0.0, -20.0, NORTH).radius == pytest.approx(20.0 * math.sqrt(3.0))


def test_parallel_lines_have_no_corner_and_a_corner_behind_no_arc():
    assert turn.corner(Goal(0.0, 50.0, approach_deg=90.0), 0.0, 0.0, NORTH) is None
    past = turn.corner(EAST, 0.0, 5.0, NORTH)  # 5 m past the cross road
    assert past.before == pytest.approx(-5.0) and past.radius == 0.0


@pytest.mark.parametrize(
    ("target", "y", "expected", "why"),
    [
        (EAST, -20.0, True, "90 deg, widest arc 20 m"),
        (Goal(35.0, 0.0, approach_deg=0.0), -35.0, False, "90 deg, widest arc 35 m: a bend"),
        (Goal(10.0, 0.0, approach_deg=50.0), -20.0, False, "40 deg (arc 22 m): not a turn"),
        (Goal(30.0, 0.0, approach_deg=180.0), -20.0, True, "the target before the corner"),
    ],
)
def test_a_sharp_turn_is_more_than_45_deg_with_an_arc_under_30_m(target, y, expected, why):
    assert (turn.turning(target, 0.0, y, NORTH, ON) is not None) is expected, why


def test_a_target_beyond_R_lidar_is_no_turn_yet():
    """The target is hypot(30, 20) = 36.06 m from the truck."""
    assert turn.turning(EAST, 0.0, -20.0, NORTH, replace(ON, R_lidar=36.0)) is None
    assert turn.turning(EAST, 0.0, -20.0, NORTH, replace(ON, R_lidar=36.1)) is not None


def test_without_U_turn_there_is_no_turn():
    assert turn.turning(EAST, 0.0, -20.0, NORTH, PlannerSettings()) is None
    assert turn.settings_for(EAST, 0.0, -20.0, NORTH, PlannerSettings()) == PlannerSettings()


@pytest.mark.parametrize(("y", "reach"), [(-28.0, 20.0), (-20.0, 15.0), (-2.0, 15.0)])
def test_a_turn_ends_slow_and_short_of_the_corner(y, reach):
    """Plans end at U_turn at most, TURN_LEAD = 8 m before the corner, at least 15 m out."""
    s = turn.settings_for(EAST, 0.0, y, NORTH, ON)
    assert s.U_threshold == 3.0
    assert s.R_lidar == pytest.approx(reach)
    assert s.weights == ON.weights and s.U_turn == ON.U_turn


def test_off_the_turn_the_settings_stay():
    bend = Goal(100.0, 50.0, approach_deg=30.0)
    assert turn.settings_for(bend, 0.0, 0.0, 0.0, ON) is ON


def test_bad_turn_speeds_are_refused():
    with pytest.raises(ValueError, match="U_turn"):
        PlannerSettings(U_turn=-1.0)
    with pytest.raises(ScenarioError, match=r"turn.toml: planner: .*U_turn must be >= 0, got -3"):
        parse(with_planner("U_turn", "-3"), "turn.toml")
    assert dict(parse(with_planner("U_turn", "3"), "turn.toml").planner)["U_turn"] == 3.0
