"""Scenario files: a good one round-trips, every kind of bad one is refused naming the field."""

import math
from concurrent.futures import ProcessPoolExecutor

import pytest

from agv_core.sim import scenario as sc

GOOD = """
name = "demo"
[start]
x = 400.0
y = 100.0
heading_deg = 90.0
speed = 20.0
[goal]
x = 400.0
y = 650.0
approach_deg = 90.0
tolerance = 5.0
[[obstacles]]
polygon = [[380.0, 300.0], [420.0, 300.0], [420.0, 310.0], [380.0, 310.0]]
[[obstacles]]
circle = { center = [450.0, 420.0], radius = 8.0 }
[lidar]
range = 90.0
[planner]
U_threshold = 15.0
w_t = 0.1
margin_buffer = 0.8
[sim]
max_time = 45.0
"""


def test_a_good_file_loads_with_its_values(tmp_path):
    path = tmp_path / "field.toml"
    path.write_text(GOOD)
    s = sc.load(path)
    assert s.name == "demo"
    assert (s.start.x, s.start.y, s.start.speed) == (400.0, 100.0, 20.0)
    assert s.start.psi == pytest.approx(math.pi / 2)
    assert s.goal.phi_g == pytest.approx(math.pi / 2)
    assert len(s.obstacles) == 2 and s.max_time == 45.0
    assert s.world().obstacles[0].area == pytest.approx(40.0 * 10.0)
    # The circle's polygon contains the circle (edges tangent to it).
    assert s.world().obstacles[1].area >= math.pi * 8.0**2
    settings = s.planner_settings()
    assert settings.U_threshold == 15.0 and settings.weights.w_t == 0.1
    assert settings.R_lidar == 90.0
    assert s.region_settings().margin_buffer == 0.8


def test_writing_round_trips(tmp_path):
    s = sc.parse(GOOD, "good.toml")
    path = tmp_path / "again.toml"
    sc.save(s, path)
    assert sc.load(path) == s


def test_without_its_own_u_threshold_a_scenario_may_end_1_m_per_s_above_its_start_speed():
    for speed in (12.0, 20.0, 25.0):
        text = GOOD.replace("U_threshold = 15.0\n", "").replace("speed = 20.0", f"speed = {speed}")
        assert sc.parse(text).planner_settings().U_threshold == speed + 1.0


def test_the_budget_is_work_unless_the_file_asks_for_wall():
    assert sc.parse(GOOD).planner_settings().budget == "work"
    wall = sc.parse(GOOD.replace("w_t = 0.1", 'w_t = 0.1\nbudget = "wall"'))
    assert wall.planner_settings().budget == "wall"
    assert sc.parse(sc.dumps(wall)) == wall
    assert wall.with_planner(budget="work").planner_settings().budget == "work"


def test_codegen_is_off_unless_the_file_asks_for_it():
    assert sc.parse(GOOD).planner_settings().codegen == "off"
    on = sc.parse(GOOD.replace("w_t = 0.1", 'w_t = 0.1\ncodegen = "on"'))
    assert on.planner_settings().codegen == "on"
    assert sc.parse(sc.dumps(on)) == on


def test_name_defaults_to_the_file_stem(tmp_path):
    path = tmp_path / "my_field.toml"
    path.write_text(GOOD.replace('name = "demo"\n', ""))
    assert sc.load(path).name == "my_field"


def _bad(text: str) -> sc.ScenarioError:
    with pytest.raises(sc.ScenarioError) as info:
        sc.parse(text, "bad.toml")
    assert str(info.value).startswith("bad.toml: ")
    assert "\n" not in str(info.value)
    return info.value


@pytest.mark.parametrize(
    ("old", "new", "where"),
    [
        ("[goal]\nx = 400.0\ny = 650.0\n", "[gaol]\nx = 400.0\ny = 650.0\n", "gaol"),
        ("speed = 20.0", 'speed = "fast"', "start.speed"),
        ("speed = 20.0", "speed = nan", "start.speed"),
        ("tolerance = 5.0", "tolerance = inf", "goal.tolerance"),
        ("speed = 20.0", "speed = -1.0", "start.speed"),
        (
            "[420.0, 300.0], [420.0, 310.0], [380.0, 310.0]]",
            "[420.0, 300.0]]",
            "obstacles[0].polygon",
        ),
        (
            "[420.0, 310.0], [380.0, 310.0]]",
            "[380.0, 310.0], [420.0, 310.0]]",
            "obstacles[0].polygon",
        ),
        ("radius = 8.0", "radius = 0.0", "obstacles[1].circle.radius"),
        ("w_t = 0.1", "w_tt = 0.1", "planner.w_tt"),
        ("w_t = 0.1", "w_t = -0.1", "planner"),
        ("w_t = 0.1", 'budget = "cpu"', "planner.budget"),
        ("w_t = 0.1", "budget = 1", "planner.budget"),
        ("w_t = 0.1", 'codegen = "fast"', "planner.codegen"),
        ("max_time = 45.0", "max_time = 45.0\nsteps = 3", "sim.steps"),
        ("[lidar]\nrange = 90.0", "[lidar]\nrange = 90.0\nfov = 1", "lidar.fov"),
        ("[lidar]\nrange = 90.0", "[lidar]\nnoise_std = -0.1", "lidar.noise_std"),
        ("[lidar]\nrange = 90.0", "[lidar]\nnoise_std = 6.0", "lidar.noise_std"),
        ("[lidar]\nrange = 90.0", '[lidar]\ndropout = "some"', "lidar.dropout"),
        ("[lidar]\nrange = 90.0", "[lidar]\ndropout = 0.95", "lidar.dropout"),
        ("[lidar]\nrange = 90.0", "[lidar]\nseed = 1.5", "lidar.seed"),
        ("[lidar]\nrange = 90.0", "[lidar]\nseed = -1", "lidar.seed"),
    ],
)
def test_bad_files_are_refused_naming_the_field(old, new, where):
    assert old in GOOD
    error = _bad(GOOD.replace(old, new))
    assert error.where == where


def test_a_noisy_lidar_round_trips():
    text = GOOD.replace("[lidar]\nrange = 90.0", "[lidar]\nrange = 90.0\nnoise_std = 0.1\nseed = 4")
    scenario = sc.parse(text, "noisy.toml")
    assert (scenario.lidar.noise_std, scenario.lidar.dropout, scenario.lidar.seed) == (0.1, 0.0, 4)
    assert sc.parse(sc.dumps(scenario), "again.toml") == scenario
    assert "noise_std" not in sc.dumps(sc.parse(GOOD, "quiet.toml"))  # a perfect sensor: as before


def test_missing_section_is_named():
    start = GOOD.index("[start]")
    end = GOOD.index("[goal]")
    assert _bad(GOOD[:start] + GOOD[end:]).where == "start"


def test_not_toml_is_refused():
    assert "not valid TOML" in str(_bad("this is = = not toml"))


def test_start_touching_an_obstacle_is_refused():
    # The truck's body reaches 0.9 m ahead of the planning point: 299.5 puts it into the wall.
    error = _bad(GOOD.replace("y = 100.0", "y = 299.5", 1))
    assert error.where == "start" and "obstacles[0]" in error.problem


def test_goal_inside_an_obstacle_is_refused():
    error = _bad(GOOD.replace("y = 650.0", "y = 305.0"))
    assert error.where == "goal"


def test_unreadable_file_names_it(tmp_path):
    with pytest.raises(sc.ScenarioError, match=r"missing\.toml"):
        sc.load(tmp_path / "missing.toml")


def test_dumps_writes_each_obstacle_on_one_line_and_loads_back():
    field = sc.parse(GOOD).with_planner(w_I2=1e-05)
    text = sc.dumps(field)
    lines = text.splitlines()
    kinds = [line.split(" = ")[0] for line in lines if line.startswith(("polygon", "circle"))]
    assert len(kinds) == len(field.obstacles)
    assert all(
        line.endswith(("]", "}")) for line in lines if line.startswith(("polygon", "circle"))
    )
    assert sc.parse(text) == field


def test_a_bad_file_loaded_in_a_worker_process_is_refused_in_the_parent_as_there(tmp_path):
    path = tmp_path / "fast.toml"
    path.write_text(GOOD.replace("speed = 20.0", "speed = 33.0"))
    with ProcessPoolExecutor(1) as pool, pytest.raises(sc.ScenarioError) as info:
        pool.submit(sc.load, path).result(timeout=120)
    assert (info.value.source, info.value.where) == (str(path), "start.speed")
    assert "got 33.0" in info.value.problem and str(info.value).startswith(f"{path}: start.speed")
