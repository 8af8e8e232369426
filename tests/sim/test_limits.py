"""The scenario loader's bounds (agv_core.sim.limits): hostile values refused, naming the field."""

import time

import pytest

from agv_core.planning.settings import INTEGER_FIELDS
from agv_core.sim import scenario as sc
from agv_core.sim.limits import INTEGER_LIMITS, LIMITS
from agv_core.vehicle.params import VehicleParams
from tests.sim.test_scenario import GOOD

BIG_INT = "1" + "0" * 400


def _refused(text: str) -> sc.ScenarioError:
    t0 = time.perf_counter()
    with pytest.raises(sc.ScenarioError) as info:
        sc.parse(text, "bad.toml")
    assert time.perf_counter() - t0 < 5.0  # a refusal never waits for a simulation to start
    message = str(info.value)
    assert message.startswith("bad.toml: ") and "\n" not in message and len(message) < 800
    return info.value


@pytest.mark.parametrize(
    ("old", "new", "where"),
    [
        ("x = 400.0", "x = 1e308", "start.x"),
        ("y = 100.0", "y = -1e7", "start.y"),
        ("heading_deg = 90.0", "heading_deg = 1e308", "start.heading_deg"),
        ("heading_deg = 90.0", f"heading_deg = {BIG_INT}", "start.heading_deg"),
        ("speed = 20.0", "speed = 1e308", "start.speed"),
        ("speed = 20.0", f"speed = {BIG_INT}", "start.speed"),
        ("y = 650.0", "y = 1e308", "goal.y"),
        ("approach_deg = 90.0", "approach_deg = -1e300", "goal.approach_deg"),
        ("tolerance = 5.0", "tolerance = 1e308", "goal.tolerance"),
        (
            "[420.0, 310.0], [380.0, 310.0]]",
            "[420.0, 1e308], [380.0, 310.0]]",
            "obstacles[0].polygon",
        ),
        ("[450.0, 420.0]", f"[{BIG_INT}, 420.0]", "obstacles[1].circle.center"),
        ("radius = 8.0", "radius = 1e300", "obstacles[1].circle.radius"),
        ("range = 90.0", "range = 1e308", "lidar.range"),
        ("range = 90.0", "range = 90.0\nresolution_deg = 1.8e-5", "lidar.resolution_deg"),
        ("max_time = 45.0", "max_time = 1e308", "sim.max_time"),
        ("w_t = 0.1", "w_t = 1e308", "planner.w_t"),
        ("w_t = 0.1", f"w_t = {BIG_INT}", "planner.w_t"),
        ("w_t = 0.1", "intervals = 1000000", "planner.intervals"),
        ("w_t = 0.1", f"degree = {BIG_INT}", "planner.degree"),
        ("w_t = 0.1", "max_sequences = 100000", "planner.max_sequences"),
        ("w_t = 0.1", "solve_time_cap = 1e5", "planner.solve_time_cap"),
        ("w_t = 0.1", "t_exec = 1000.0", "planner.t_exec"),
        ("w_t = 0.1", "t_exec = 1e-6", "planner.t_exec"),
        ('name = "demo"', f'name = "{"x" * 1000}"', "name"),
        ('name = "demo"', 'name = "a\\nb"', "name"),
        ('name = "demo"', 'name = "a\\u001b[2Jb"', "name"),
        ("range = 90.0", "range = 1e-300", "lidar.range"),
        ("range = 90.0", "range = 4.9", "lidar.range"),
        ("range = 90.0", "range = 90.0\nresolution_deg = 1e-306", "lidar.resolution_deg"),
        ("margin_buffer = 0.8", "margin_buffer = 50.0", "planner"),
        ("w_t = 0.1", "simplify_tol = 50.0", "planner"),
    ],
)
def test_huge_values_are_refused_naming_the_field(old, new, where):
    assert old in GOOD
    assert _refused(GOOD.replace(old, new, 1)).where == where


def test_a_start_speed_above_the_trucks_top_speed_is_refused():
    error = _refused(GOOD.replace("speed = 20.0", "speed = 1000.0"))
    assert error.where == "start.speed"
    assert f"{VehicleParams().U_max:g} m/s" in error.problem


def test_the_top_speed_itself_is_allowed():
    text = GOOD.replace("speed = 20.0", f"speed = {VehicleParams().U_max}")
    assert sc.parse(text).start.speed == VehicleParams().U_max


def test_a_goal_within_its_tolerance_of_the_start_is_refused():
    # start (400, 100), goal moved to (403, 104): 5 m away, the tolerance is 5 m
    text = GOOD.replace("x = 400.0\ny = 650.0", "x = 403.0\ny = 104.0")
    error = _refused(text)
    assert error.where == "goal" and "tolerance" in error.problem
    assert sc.parse(GOOD.replace("x = 400.0\ny = 650.0", "x = 403.0\ny = 104.1"))


def test_more_rays_than_the_limit_are_refused_at_once():
    # 360 deg at the finest resolution, 0.01 deg: 36000 rays, the limit is 7201 (0.05 deg, 360 deg)
    text = GOOD.replace("range = 90.0", "range = 90.0\nresolution_deg = 0.01\nfov_deg = 360.0")
    error = _refused(text)
    assert error.where == "lidar.resolution_deg" and "36000 rays" in error.problem


def test_the_finest_lidar_allowed_loads():
    text = GOOD.replace("range = 90.0", "range = 90.0\nresolution_deg = 0.05\nfov_deg = 360.0")
    assert sc.parse(text).lidar.n_rays == 7200


def _with_circles(n: int) -> str:
    rows = (f"[[obstacles]]\ncircle = {{center = [{600 + i % 50}, {i // 50}], radius = 0.2}}"
            for i in range(n))  # fmt: skip
    return GOOD + "\n".join(rows) + "\n"


def test_more_obstacles_than_the_limit_are_refused_before_any_is_built():
    error = _refused(_with_circles(LIMITS.obstacles + 1))
    assert error.where == "obstacles" and str(LIMITS.obstacles) in error.problem


def test_a_polygon_with_too_many_vertices_is_refused():
    points = ", ".join(f"[{i}.0, 0.0]" for i in range(LIMITS.vertices + 1))
    error = _refused(GOOD + f"[[obstacles]]\npolygon = [{points}]\n")
    assert error.where == "obstacles[2].polygon"


def test_too_many_vertices_in_all_are_refused():
    per = LIMITS.vertices
    big = ", ".join(f"[{700 + i}.0, {i % 2}.5]" for i in range(per))
    n = LIMITS.total_vertices // per + 1
    rows = [f"[[obstacles]]\npolygon = [{big}]"] * n
    error = _refused(GOOD + "\n".join(rows) + "\n")
    assert error.where == "obstacles" and "vertices in all" in error.problem


def test_a_fine_lidar_over_many_vertices_is_refused():
    # 0.05 deg over 360 deg: 7200 rays; 45 circles of 32 sides beside the 2 obstacles of GOOD
    fine = GOOD.replace("range = 90.0", "range = 90.0\nresolution_deg = 0.05\nfov_deg = 360.0")
    vertices = 4 + 32 + 45 * 32
    assert 7200 * vertices > LIMITS.lidar_work
    error = _refused(fine + _with_circles(45)[len(GOOD) :])
    assert error.where == "lidar" and f"{vertices} obstacle vertices" in error.problem
    assert sc.parse(GOOD + _with_circles(45)[len(GOOD) :])  # the default 361 rays are fine


def test_a_file_over_the_size_limit_is_refused_unread(tmp_path):
    path = tmp_path / "big.toml"
    path.write_text(GOOD + "#" * LIMITS.file_bytes)
    with pytest.raises(sc.ScenarioError, match=r"big\.toml: larger than"):
        sc.load(path)


def test_deep_nesting_is_refused():
    text = GOOD.replace('name = "demo"', "name = " + "[" * 100_000 + "]" * 100_000)
    assert "nested deeper" in _refused(text).problem
    shallow = GOOD.replace('name = "demo"', "name = " + "[" * 20 + "]" * 20)
    assert "nested deeper" in _refused(shallow).problem


def test_a_fifo_or_folder_is_not_read(tmp_path):
    with pytest.raises(sc.ScenarioError, match="not a regular file"):
        sc.load(tmp_path)
    fifo = tmp_path / "pipe.toml"
    import os

    os.mkfifo(fifo)
    with pytest.raises(sc.ScenarioError, match="not a regular file"):
        sc.load(fifo)  # would block forever if opened


def test_every_integer_setting_has_a_limit_and_the_defaults_are_within_it():
    from agv_core.planning.settings import PlannerSettings
    from agv_core.sim.truck import vehicle_region_settings

    assert set(INTEGER_FIELDS) <= set(INTEGER_LIMITS)
    for name in INTEGER_FIELDS:
        assert getattr(PlannerSettings(), name) <= INTEGER_LIMITS[name]
    regions = vehicle_region_settings(VehicleParams())
    assert regions.max_sequences <= INTEGER_LIMITS["max_sequences"]


def test_the_shipped_scenarios_are_well_within_the_limits():
    from pathlib import Path

    folder = Path(__file__).resolve().parents[2] / "assets" / "scenarios"
    for path in folder.glob("*.toml"):
        scenario = sc.load(path)
        assert path.stat().st_size < LIMITS.file_bytes / 100
        assert len(scenario.obstacles) < LIMITS.obstacles / 100
        assert scenario.lidar.n_rays <= LIMITS.lidar_rays / 10


@pytest.mark.parametrize("key", ['"a\\nb"', '"' + "k" * 10_000 + '"'])
def test_an_odd_key_is_named_on_one_short_line(key):
    error = _refused(GOOD.replace("w_t = 0.1", f"{key} = 1.0"))
    assert error.where.startswith("planner.")


def test_the_shortest_range_and_finest_resolution_allowed_load():
    """A range of 5 m (the truck is 4.6 m long) and 0.01 deg rays over a narrow view."""
    text = GOOD.replace("range = 90.0", "range = 5.0\nresolution_deg = 0.01\nfov_deg = 10.0")
    assert sc.parse(text).lidar.n_rays == 1001


def test_the_widest_buffer_and_coarsest_tolerance_allowed_load():
    text = GOOD.replace("margin_buffer = 0.8", "margin_buffer = 10.0\nsimplify_tol = 5.0")
    settings = sc.parse(text).region_settings()
    assert (settings.margin_buffer, settings.simplify_tol) == (10.0, 5.0)
