"""Paper scenario 2 through ``agv simulate``: the paper's outcome (Fig. 14), and the same run on
an idle machine and with every core busy elsewhere.

The scenario is the hardest shipped run for the planner (its steps near the chicane take the
longest solves). It runs once as it is and once while three busy-loop processes compete for the
machine's cores; with the default work budget the traces and summaries must be identical, apart
from the wall-clock fields.
"""

import csv
import json
import subprocess
import sys
from pathlib import Path

import pytest

from tests.cli import agv

SCENARIO = Path(__file__).resolve().parents[2] / "assets" / "scenarios" / "paper_s2.toml"
WALL_FIELDS = ("wall_time_s", "solve_time_p50_s", "solve_time_p95_s", "solve_time_max_s")
BURNERS = 3


def simulate(out: Path) -> None:
    result = agv("simulate", str(SCENARIO), "--mode", "both", "--out", str(out), timeout=900)
    assert result.returncode == 0, result.stderr


@pytest.fixture(scope="module")
def runs(tmp_path_factory) -> tuple[Path, Path]:
    idle, loaded = tmp_path_factory.mktemp("idle"), tmp_path_factory.mktemp("loaded")
    simulate(idle)
    burners = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(BURNERS)]
    try:
        simulate(loaded)
    finally:
        for burner in burners:
            burner.kill()
            burner.wait()
    return idle, loaded


def summary(folder: Path, mode: str) -> dict:
    return json.loads((folder / mode / "summary.json").read_text())


@pytest.mark.parametrize("mode", ["variable", "constant"])
def test_a_loaded_machine_gives_the_same_trace_and_summary(runs, mode):
    idle, loaded = runs
    assert (idle / mode / "trace.csv").read_bytes() == (loaded / mode / "trace.csv").read_bytes()
    a, b = summary(idle, mode), summary(loaded, mode)
    assert a["budget"] == "work"
    assert {k: v for k, v in a.items() if k not in WALL_FIELDS} == {
        k: v for k, v in b.items() if k not in WALL_FIELDS
    }


def column(folder: Path, mode: str, name: str) -> list[float]:
    with (folder / mode / "trace.csv").open() as f:
        return [float(row[name]) for row in csv.DictReader(f)]


def test_steering_alone_collides_with_the_chicane(runs):
    assert summary(runs[0], "constant")["outcome"] == "collision"


def test_combined_control_plans_the_slow_down_and_clears_the_chicane(runs):
    """The paper's variable-speed truck slows to about 10 m/s, clears the field with every tire
    loaded, and speeds up again; here the OCP plans that slow-down itself (at most one fallback)."""
    idle = runs[0]
    s = summary(idle, "variable")
    assert s["outcome"] == "reached"
    assert s["fallbacks"] <= 1
    assert 8.0 <= s["min_speed_mps"] <= 12.0
    assert s["min_clearance_m"] > 0.0 and s["min_rear_fz_n"] > 1000.0
    speed, y = column(idle, "variable", "U"), column(idle, "variable", "y")
    beyond = [u for u, at in zip(speed, y, strict=True) if at > 400.0]  # past the second wall
    assert max(beyond) > min(beyond) + 5.0
