"""The aim point and the final approach's weight (planning/approach.py), against hand-computed
geometry: a target at (100, 0) to be passed heading east (phi_g = 0), R_lidar 100 m."""

from __future__ import annotations

import math

import pytest

from agv_core.planning import approach
from agv_core.planning.plan import Goal
from agv_core.planning.settings import PlannerSettings, Weights
from agv_core.sim.scenario import ScenarioError, parse
from tests.planning.scenario_text import with_planner

TARGET = Goal(100.0, 0.0, approach_deg=0.0, tolerance=1.75)
ON = PlannerSettings(w_I2_approach=0.01)  # approach_cone_deg 30 by default
OFF = PlannerSettings()


@pytest.mark.parametrize(
    ("x", "y", "psi_deg", "expected", "why"),
    [
        (50.0, 2.0, 0.0, True, "2.3 deg off the line, heading along it"),
        (50.0, 2.0, 29.0, True, "heading 29 deg off phi_g"),
        (50.0, 2.0, 31.0, False, "heading 31 deg off phi_g"),
        (50.0, 27.0, 0.0, True, "bearing atan(27/50) = 28.4 deg"),
        (50.0, 30.0, 0.0, False, "bearing atan(30/50) = 31.0 deg"),
        (50.0, -30.0, 0.0, False, "bearing 31.0 deg the other way"),
        (0.5, 0.0, 0.0, True, "99.5 m from the target"),
        (-0.5, 0.0, 0.0, False, "100.5 m from it, beyond R_lidar"),
        (101.0, 0.0, 0.0, False, "past the target: bearing 180 deg"),
    ],
)
def test_final_approach_is_the_cone_behind_the_target(x, y, psi_deg, expected, why):
    assert approach.on_final_approach(TARGET, x, y, math.radians(psi_deg), ON) is expected, why


def test_without_the_weight_there_is_no_final_approach():
    assert not approach.on_final_approach(TARGET, 50.0, 0.0, 0.0, OFF)
    assert approach.weights(TARGET, 50.0, 0.0, 0.0, OFF) == OFF.weights


def test_the_aim_lies_beyond_the_target_on_the_line_through_it():
    # from (50, 2), off the final approach: 100 m beyond the target along (50, -2)/|(50, -2)|
    aim = approach.aim(TARGET, 50.0, 2.0, 0.0, OFF)
    n = math.hypot(50.0, 2.0)
    assert (aim.x, aim.y) == pytest.approx((100.0 + 100.0 * 50.0 / n, -100.0 * 2.0 / n))
    assert aim.approach_deg == TARGET.approach_deg and aim.tolerance == TARGET.tolerance


def test_on_the_final_approach_the_aim_lies_on_the_approach_line():
    aim = approach.aim(TARGET, 50.0, 2.0, 0.0, ON)
    assert (aim.x, aim.y) == pytest.approx((200.0, 0.0))
    # so I2's line (through the aim along phi_g, Eq. 30) is the target's own line, y = 0


def test_past_the_target_the_aim_is_the_target():
    assert approach.aim(TARGET, 101.0, 3.0, 0.0, ON) == TARGET
    assert approach.aim(TARGET, 101.0, 3.0, 0.0, OFF) == TARGET


def test_the_weight_raises_w_i2_on_the_final_approach_only():
    assert approach.weights(TARGET, 50.0, 2.0, 0.0, ON).w_I2 == 0.01
    assert approach.weights(TARGET, 50.0, 2.0, math.radians(45.0), ON) == ON.weights
    larger = PlannerSettings(w_I2_approach=0.01, weights=Weights(w_I2=0.1))
    assert approach.weights(TARGET, 50.0, 2.0, 0.0, larger).w_I2 == 0.1


@pytest.mark.parametrize(
    ("key", "value"),
    [("w_I2_approach", -0.01), ("approach_cone_deg", 0.0), ("approach_cone_deg", 91.0)],
)
def test_bad_approach_settings_are_refused(key, value):
    with pytest.raises(ValueError, match=key):
        PlannerSettings(**{key: value})
    with pytest.raises(ScenarioError, match=key):
        parse(with_planner(key, str(value)), "road.toml")
