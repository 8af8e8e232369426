"""The keep-out check of a plan against moving obstacles' predicted places (keep_out.py)."""

import math

import numpy as np
import pytest
import shapely

from agv_core.planning import Candidate
from agv_core.planning.footprint import body_circles
from agv_core.planning.keep_out import KeepOut, MovingObstacle
from agv_core.planning.plan import Trajectory
from agv_core.planning.planner import choose_clear
from agv_core.vehicle.params import VehicleParams

P = VehicleParams()
CIRCLES = body_circles(P, 3)
CLEARANCE, WIDENING = 0.5, 0.5
FIELD = shapely.box(-10.0, -10.0, 100.0, 10.0)


def straight(U: float, T: float, n: int = 81) -> Trajectory:
    """The front axle point along +x at speed U from the origin for T seconds."""
    t = np.linspace(0.0, T, n)
    zero = np.zeros(n)
    return Trajectory(t, U * t, zero, zero, np.full(n, U), zero, zero, zero, zero, zero, zero)


def keep_out(*moving: MovingObstacle, spread: float = 0.0, area=FIELD) -> KeepOut:
    return KeepOut(moving, area, CIRCLES, CLEARANCE, spread)


def test_an_obstacle_keeping_pace_beside_the_truck_keeps_the_gap_of_its_place():
    # A point 5 m left of the front axle moving with the truck: the nearest circle centre lies
    # on the axis d_j ahead of the axle, so the gap is sqrt(d_j^2 + 25) - r - clearance - widening.
    share = P.length / 3
    d = min((P.front_overhang - (j + 0.5) * share for j in range(3)), key=abs)
    r = math.hypot(share / 2, P.width / 2)
    expected = math.hypot(d, 5.0) - r - CLEARANCE - WIDENING
    beside = MovingObstacle(np.array([[0.0, 5.0]]), (10.0, 0.0), WIDENING)
    assert keep_out(beside).gap(straight(10.0, 4.0)) == pytest.approx(expected, abs=1e-9)
    # its place widens by spread per second: at the plan's end (4 s) by 4 spread
    widened = keep_out(beside, spread=0.1).gap(straight(10.0, 4.0))
    assert widened == pytest.approx(expected - 0.4, abs=1e-9)


def test_a_crossing_obstacle_is_met_where_the_plan_is_when_it_gets_there():
    # The truck at 10 m/s is at x = 40 m at 4 s; a point crossing at 5 m/s from y = 20 m
    # reaches the truck's line there and then: the plan runs into it.
    meets = MovingObstacle(np.array([[40.0, 20.0]]), (0.0, -5.0), WIDENING)
    assert keep_out(meets).gap(straight(10.0, 6.0)) < -1.0
    assert not keep_out(meets).clear(straight(10.0, 6.0))
    # Starting 20 m further it crosses at 8 s, when the truck is 40 m past: the plan is
    # clear although the point crosses the plan's path (a sweep would close it).
    later = MovingObstacle(np.array([[40.0, 40.0]]), (0.0, -5.0), WIDENING)
    assert keep_out(later).gap(straight(10.0, 6.0)) > 1.0
    assert keep_out(later).clear(straight(10.0, 6.0))


def test_a_plan_that_leaves_the_safe_area_seen_is_not_clear():
    short = shapely.box(-10.0, -10.0, 30.0, 10.0)
    assert keep_out(area=short).inside(straight(10.0, 2.0))
    assert not keep_out(area=short).inside(straight(10.0, 4.0))
    assert not keep_out(area=short).clear(straight(10.0, 4.0))


def _candidate(cost: float, feasible: bool, trajectory: Trajectory) -> Candidate:
    return Candidate((0,), "Solve_Succeeded", False, cost, 0.0, 0, trajectory, feasible=feasible)


def test_the_cheapest_feasible_plan_that_keeps_out_is_chosen():
    meets = MovingObstacle(np.array([[40.0, 20.0]]), (0.0, -5.0), WIDENING)
    check = keep_out(meets)
    into, past = straight(10.0, 6.0), straight(10.0, 2.0)  # the short one ends before x = 40
    candidates = [
        _candidate(1.0, True, into),  # cheapest, but runs into the obstacle
        _candidate(2.0, False, past),  # keeps out, but stopped at an infeasible iterate
        _candidate(4.0, True, past),
        _candidate(3.0, True, past),
    ]
    assert choose_clear(candidates, check) == 3
    assert choose_clear(candidates[:2], check) is None
