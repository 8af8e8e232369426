"""``agv bench fields`` refuses bad arguments with exit 2 and one line naming the argument."""

import socket
import time

import pytest

from tests.cli import refusal
from tests.sweep.conftest import EASY, agv


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.mark.parametrize(
    ("args", "words"),
    [
        (("--n", "-3"), ("--n", "-3")),
        (("--n", "0"), ("--n",)),
        (("--n", "many"), ("--n", "many")),
        (("--modes", "variable,fast"), ("--modes", "fast")),
        (("--modes", ""), ("--modes",)),
        (("--speeds", "10,abc"), ("--speeds", "abc")),
        (("--speeds=10,-5",), ("--speeds", "-5")),
        (("--speeds", "0"), ("--speeds",)),
        (("--workers", "0"), ("--workers",)),
        (("--size-max", "50"), ("--size-max",)),
        (("--length", "-100"), ("--length",)),
        (("--planner", "w_tt=1"), ("--planner", "w_tt")),
        (("--planner", "w_t"), ("--planner", "KEY=VALUE")),
        (("--planner", "w_t=abc"), ("--planner", "w_t")),
        (("--planner", "footprint=wheel"), ("--planner", "footprint", "wheel")),
        (("--budget", "cpu"), ("--budget", "cpu")),
        (("--preset", "sparse"), ("--preset", "sparse")),
        (("--lidar-dropout", "1.5"), ("--lidar-dropout", "1.5")),
        (("--density", "1e308"), ("--density",)),
        (("--seed", "99999999999999999999"), ("--seed",)),
        (("--seed", "-1"), ("--seed",)),
        (("--stop-room", "-2"), ("--stop-room", "-2")),
        (("--length", "1700", "--speeds", "0.9,29"), ("--length", "time limit", "0.9 m/s")),
    ],
)
def test_bad_arguments_exit_2_with_one_line(tmp_path, args, words):
    out = tmp_path / "out"
    line = refusal(agv("bench", "fields", *args, "--out", str(out)))
    assert line.startswith("agv bench fields: ")
    for word in words:
        assert word in line
    assert not out.exists()


def test_an_unreachable_scheduler_exits_2_quickly(tmp_path):
    out = tmp_path / "out"
    address = f"tcp://127.0.0.1:{free_port()}"
    started = time.monotonic()
    result = agv("bench", "fields", "--n", "2", "--scheduler", address, "--out", str(out))
    assert time.monotonic() - started < 20
    line = refusal(result)
    assert "--scheduler" in line and address in line
    assert not out.exists()


def test_a_folder_of_another_generator_is_refused(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    (out / "sweep.json").write_text('{"generator": {"corridor_length": 300.0}}')
    result = agv("bench", "fields", "--n", "1", *EASY, "--out", str(out))
    assert result.returncode == 2
    assert "other generator settings" in result.stderr and "corridor_length" in result.stderr
    assert not (out / "results.csv").exists()


def test_budget_wall_reaches_every_field_and_work_is_the_default():
    from app.cli import build_parser
    from app.sweep.command import generator_spec

    def spec(*args):
        return generator_spec(build_parser().parse_args(["bench", "fields", *args]))

    assert "budget" not in dict(spec().planner_overrides)
    wall = spec("--budget", "wall", "--planner", "w_t=0.2")
    assert dict(wall.planner_overrides) == {"budget": "wall", "w_t": 0.2}


def test_a_preset_sets_the_generator_and_speeds_and_options_given_replace_them():
    from app.cli import build_parser
    from app.sweep.command import PRESETS, generator_spec, parse_speeds

    def parsed(*args):
        return build_parser().parse_args(["bench", "fields", *args])

    dense = parsed("--preset", "dense")
    assert generator_spec(dense).density == PRESETS["dense"].generator["density"]
    assert generator_spec(dense).stop_room == PRESETS["dense"].generator["stop_room"] > 0
    assert max(parse_speeds(PRESETS["dense"].speeds)) == 29.0  # the issue: up to 29 m/s
    mine = generator_spec(parsed("--preset", "dense", "--density", "5", "--size-max", "6"))
    assert (mine.density, mine.size_max) == (5.0, 6.0)
    noisy = generator_spec(parsed("--preset", "noisy", "--lidar-dropout", "0.2"))
    assert (noisy.lidar_noise_std, noisy.lidar_dropout) == (0.3, 0.2)
    moving = generator_spec(parsed("--preset", "moving"))
    assert moving.moving_share == 0.5 and moving.lidar_noise_std == 0.0
    body = generator_spec(parsed("--planner", "footprint=body"))
    assert dict(body.planner_overrides) == {"footprint": "body"}
    plain = generator_spec(parsed())
    assert (plain.density, plain.lidar_noise_std) == (2.0, 0.0)  # FieldSpec's defaults


def test_the_static_mode_runs_variable_speed_without_tracking_and_is_named_so():
    from dataclasses import replace

    from agv_core.sim.fields import FieldSpec, make_field
    from agv_core.sim.scenario import dumps
    from app.sweep.command import parse_modes
    from app.sweep.task import run_task

    assert parse_modes("variable,static") == ("variable", "static")
    spec = FieldSpec(start_speed=10.0, moving_share=1.0, time_factor=0.01, time_extra=1.0)
    scenario = make_field(spec)
    row = run_task(dumps(scenario), "static", 10.0, 0, 0)
    assert row["mode"] == "static" and row["sim_time_s"] <= replace(spec).time_limit + 0.5
