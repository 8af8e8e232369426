"""``agv simulate`` end to end: outputs of a short run, and bad input refused with exit 2."""

import csv
import json
from pathlib import Path

import pytest

from tests.cli import agv, refusal

SHORT = """
name = "short"
[start]
x = 0.0
y = 0.0
heading_deg = 0.0
speed = 15.0
[goal]
x = 300.0
y = 0.0
approach_deg = 0.0
[[obstacles]]
polygon = [[60.0, 8.0], [70.0, 8.0], [70.0, 20.0], [60.0, 20.0]]
[sim]
max_time = 3.0
"""
KEYS = {
    "scenario", "mode", "outcome", "time_to_goal_s", "sim_time_s", "wall_time_s",
    "min_clearance_m", "min_rear_fz_n", "min_fz_n", "min_speed_mps", "max_speed_mps", "replans",
    "fallbacks", "solve_time_p50_s", "solve_time_p95_s", "solve_time_max_s", "budget",
    "solve_work_p50_s", "solve_work_p95_s", "solve_work_max_s",
}  # fmt: skip


def test_a_short_run_writes_summary_trace_and_figures(tmp_path):
    scenario = tmp_path / "short.toml"
    scenario.write_text(SHORT)
    out = tmp_path / "out"
    result = agv("simulate", str(scenario), "--mode", "both", "--out", str(out), timeout=600)
    assert result.returncode == 0, result.stderr
    for mode in ("variable", "constant"):
        summary = json.loads((out / mode / "summary.json").read_text())
        assert set(summary) >= KEYS
        assert summary["mode"] == mode and summary["scenario"] == "short"
        assert summary["budget"] == "work"
        assert summary["outcome"] == "timeout" and summary["time_to_goal_s"] is None
        assert summary["sim_time_s"] == pytest.approx(3.0, abs=0.05)
        assert summary["replans"] == 6
        with (out / mode / "trace.csv").open() as f:
            rows = list(csv.DictReader(f))
        assert len(rows) == 150
        assert float(rows[-1]["x"]) == pytest.approx(15.0 * 3.0, rel=0.1)
    assert (out / "figures.png").stat().st_size > 10_000
    assert "t = " in result.stderr


@pytest.mark.parametrize(
    ("text", "field"),
    [
        (SHORT.replace("[goal]", "[goals]"), "goals"),
        (SHORT.replace("speed = 15.0", "speed = nan"), "start.speed"),
        ("not toml at all = = =", "not valid TOML"),
    ],
)
def test_bad_input_exits_2_with_one_line_and_writes_nothing(tmp_path, text, field):
    scenario = tmp_path / "bad.toml"
    scenario.write_text(text)
    out = tmp_path / "out"
    line = refusal(agv("simulate", str(scenario), "--out", str(out)))
    assert "bad.toml" in line and field in line
    assert not out.exists()


def test_budget_wall_caps_by_wall_time_and_says_so(tmp_path):
    scenario = tmp_path / "short.toml"
    scenario.write_text(SHORT)
    out = tmp_path / "out"
    result = agv("simulate", str(scenario), "--mode", "variable", "--budget", "wall",
                 "--out", str(out), timeout=600)  # fmt: skip
    assert result.returncode == 0, result.stderr
    assert json.loads((out / "variable" / "summary.json").read_text())["budget"] == "wall"
    assert agv("simulate", str(scenario), "--budget", "cpu").returncode == 2


def test_unknown_mode_exits_2(tmp_path):
    scenario = tmp_path / "short.toml"
    scenario.write_text(SHORT)
    assert agv("simulate", str(scenario), "--mode", "fast").returncode == 2


def test_the_shipped_scenarios_all_load():
    from agv_core.sim.scenario import load

    folder = Path(__file__).resolve().parents[2] / "assets" / "scenarios"
    names = {load(p).name for p in folder.glob("*.toml")}
    assert {
        "paper_s1",
        "paper_s2",
        "open_field",
        "slalom",
        "narrow_gap",
        "offset_wall",
        "concave",
        "dead_end",
    } <= names
