"""The random field generator: every field loads, is reproducible and respects its zones."""

import math
import pickle
from dataclasses import replace

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from agv_core.sim import scenario as sc
from agv_core.sim.fields import FieldSpec, FieldSpecError, field_at_speeds, make_field

specs = st.builds(
    FieldSpec,
    seed=st.integers(0, 2**32),
    index=st.integers(0, 10_000),
    start_speed=st.sampled_from([5.0, 10.0, 15.0, 20.0, 25.0, 12.5]),
    corridor_length=st.floats(120.0, 400.0),
    corridor_width=st.floats(15.0, 60.0),
    density=st.floats(0.0, 4.0),
    size_min=st.floats(0.5, 4.0),
    size_max=st.floats(4.0, 9.0),
    shape_weights=st.tuples(st.floats(0, 3), st.floats(0, 3), st.floats(0.1, 3)),
)


@settings(max_examples=60, deadline=None)
@given(spec=specs)
def test_every_field_loads_back_from_its_file(tmp_path_factory, spec):
    field = make_field(spec)
    path = tmp_path_factory.mktemp("f") / f"{field.name}.toml"
    sc.save(field, path)
    assert sc.load(path) == field
    assert len(field.obstacles) == spec.obstacle_count


@settings(max_examples=60, deadline=None)
@given(specs)
def test_obstacles_stay_in_the_corridor_and_off_the_start_and_goal(spec):
    field = make_field(spec)
    half = spec.corridor_width / 2
    for obstacle in field.world().obstacles:
        x0, y0, x1, y1 = obstacle.bounds
        assert x0 >= spec.start_clear and x1 <= spec.corridor_length - spec.goal_clear
        assert -half <= y0 and y1 <= half
    assert field.start_blockers() == ()
    assert field.world().contains_point(field.goal.x, field.goal.y) == ()
    assert (field.start.x, field.start.y, field.start.heading_deg) == (0.0, 0.0, 0.0)
    assert (field.goal.x, field.goal.y, field.goal.approach_deg) == (spec.corridor_length, 0, 0)
    assert field.start.speed == spec.start_speed


@settings(max_examples=40, deadline=None)
@given(specs, st.sampled_from([7.0, 10.0, 18.0, 29.0]))
def test_the_same_seed_gives_the_same_field_at_every_speed(spec, other_speed):
    first, again = make_field(spec), make_field(replace(spec))
    assert sc.dumps(first) == sc.dumps(again)
    faster = make_field(replace(spec, start_speed=other_speed))
    assert faster.obstacles == first.obstacles
    assert faster.start.speed == other_speed
    both = field_at_speeds(spec, (spec.start_speed, other_speed))
    assert both[other_speed] == faster and both[spec.start_speed] == first


def test_fields_differ_from_index_to_index_and_seed_to_seed():
    base = FieldSpec(seed=3)
    layouts = {make_field(replace(base, index=i)).obstacles for i in range(10)}
    assert len(layouts) == 10
    assert make_field(replace(base, seed=4)).obstacles != make_field(base).obstacles


def test_shapes_follow_the_weights():
    circles_only = FieldSpec(shape_weights=(0.0, 1.0, 0.0), density=3.0)
    assert all(o.radius is not None for o in make_field(circles_only).obstacles)
    boxes_only = FieldSpec(shape_weights=(1.0, 0.0, 0.0), density=3.0)
    assert all(len(o.vertices) == 4 for o in make_field(boxes_only).obstacles)
    mix = [make_field(FieldSpec(index=i, density=3.0)).obstacles for i in range(5)]
    kinds = {("circle" if o.radius else len(o.vertices)) for obs in mix for o in obs}
    assert "circle" in kinds and 4 in kinds and len(kinds) >= 4


def test_planner_settings_go_into_every_file():
    spec = FieldSpec(start_speed=20.0, planner_overrides=(("w_t", 0.2), ("solve_time_cap", 5.0)))
    field = make_field(spec)
    assert dict(field.planner) == {"U_threshold": 21.0, "w_t": 0.2, "solve_time_cap": 5.0}
    settings = field.planner_settings()
    assert settings.weights.w_t == 0.2 and settings.solve_time_cap == 5.0
    again = make_field(replace(spec, planner_overrides=(("U_threshold", 30.0),)))
    assert dict(again.planner) == {"U_threshold": 30.0} and again.obstacles == field.obstacles


@pytest.mark.parametrize(
    ("changes", "name"),
    [
        ({"seed": -1}, "seed"),
        ({"index": 1.5}, "index"),
        ({"start_speed": 0.0}, "start_speed"),
        ({"corridor_length": float("nan")}, "corridor_length"),
        ({"density": -1.0}, "density"),
        ({"size_min": 5.0, "size_max": 4.0}, "size_max"),
        ({"size_max": 40.0}, "size_max"),
        ({"shape_weights": (0.0, 0.0, 0.0)}, "shape_weights"),
        ({"start_clear": 1.0}, "start_clear"),
        ({"corridor_length": 70.0}, "corridor_length"),
        ({"goal_tolerance": 180.0}, "goal_tolerance"),
        ({"planner_overrides": (("w_tt", 1.0),)}, "planner_overrides"),
        ({"planner_overrides": (("mode", "constant"),)}, "planner_overrides"),
        ({"planner_overrides": (("solve_time_cap", -1.0),)}, "planner_overrides"),
        ({"lidar_noise_std": -0.1}, "lidar_noise_std"),
        ({"lidar_noise_std": float("inf")}, "lidar_noise_std"),
        ({"lidar_dropout": 0.95}, "lidar_dropout"),
        ({"moving_share": 1.5}, "moving_share"),
        ({"moving_speed_min": 9.0, "moving_speed_max": 8.0}, "moving_speed_max"),
        ({"moving_speed_max": 51.0}, "moving_speed_max"),
        ({"stop_room": -1.0}, "stop_room"),
        ({"stop_room": float("nan")}, "stop_room"),
        ({"stop_room": 1e6}, "stop_room"),
        ({"stop_room": 40.0, "corridor_length": 999_990.0, "start_speed": 29.0}, "stop_room"),
    ],
)
def test_bad_parameters_are_refused_naming_the_field(changes, name):
    with pytest.raises(FieldSpecError) as info:
        FieldSpec(**changes)
    assert info.value.name == name
    again = pickle.loads(pickle.dumps(info.value))  # as a worker process sends it back
    assert (type(again), again.name, str(again)) == (FieldSpecError, name, str(info.value))


def test_a_noisy_field_sees_the_same_noise_at_every_speed_and_its_own_per_field(tmp_path):
    spec = FieldSpec(index=2, lidar_noise_std=0.3, lidar_dropout=0.1)
    at = field_at_speeds(spec, (10.0, 20.0))
    first, second = at[10.0].lidar, at[20.0].lidar
    assert (first.noise_std, first.dropout) == (0.3, 0.1)
    assert first == second
    other = make_field(replace(spec, index=3)).lidar
    assert other.seed != first.seed
    path = tmp_path / "noisy.toml"
    path.write_text(sc.dumps(at[10.0]))
    assert sc.load(path).lidar == first
    assert not make_field(FieldSpec(index=2)).lidar.noisy


def test_moving_obstacles_keep_the_layout_and_move_within_the_speeds():
    still = make_field(FieldSpec(index=4, density=6.0))
    spec = FieldSpec(index=4, density=6.0, moving_share=0.5, moving_speed_min=3.0)
    moving = make_field(spec)
    assert [o.polygon().wkt for o in moving.obstacles] == [o.polygon().wkt for o in still.obstacles]
    assert not any(o.moving for o in still.obstacles)
    speeds = [math.hypot(*o.velocity) for o in moving.obstacles if o.moving]
    assert 0 < len(speeds) < len(moving.obstacles)  # 14 obstacles, each moving with p = 0.5
    assert all(3.0 - 1e-3 <= v <= 8.0 + 1e-3 for v in speeds)  # written in mm/s
    everyone = make_field(replace(spec, moving_share=1.0))
    assert all(o.moving for o in everyone.obstacles)
    at = field_at_speeds(spec, (10.0, 20.0))
    assert at[10.0].obstacles == at[20.0].obstacles == moving.obstacles
