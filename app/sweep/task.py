"""One run of a sweep, as a top-level function of plain data (it pickles for any pool).

Each worker process builds its own ``Simulation``; the solvers are built once per process (the
closed loop's shared solver cache), so a worker's first run takes longer to start. CasADi's
solvers are not safe to build or call from several threads at once (a Dask worker started
without ``--nthreads 1`` runs tasks in threads: evaluations came back NaN and the process
crashed), so the runs of one process take turns.
"""

from __future__ import annotations

import math
import os
import socket
import threading
from typing import Any

from agv_core.sim.closed_loop import Simulation
from agv_core.sim.scenario import Scenario, parse

_ONE_RUN_AT_A_TIME = threading.Lock()
STATIC = "static"  # the sweep's ablation: variable speed, every scan taken as standing


def straight_time(scenario: Scenario) -> float:
    """Time to the goal's reach circle along the straight line at the start speed [s]."""
    s, g = scenario.start, scenario.goal
    distance = max(math.hypot(g.x - s.x, g.y - s.y) - g.tolerance, 0.0)
    return distance / s.speed


def row_from_summary(
    summary: dict[str, Any], scenario: Scenario, field: int, seed: int, speed: float
) -> dict[str, Any]:
    """The results.csv row of one run from its closed-loop summary."""
    straight = straight_time(scenario)
    goal_time = summary["time_to_goal_s"]
    min_fz = summary["min_fz_n"]
    return {
        "field": field,
        "seed": seed,
        "speed": speed,
        "mode": summary["mode"],
        "outcome": summary["outcome"],
        "time_to_goal_s": goal_time,
        "straight_time_s": straight,
        "time_ratio": None if goal_time is None or straight <= 0 else goal_time / straight,
        "sim_time_s": summary["sim_time_s"],
        "wall_time_s": summary["wall_time_s"],
        "min_clearance_m": summary["min_clearance_m"],
        "min_rear_fz_n": summary["min_rear_fz_n"],
        "min_fz_n": min_fz,
        "max_speed_mps": summary["max_speed_mps"],
        "lift_off": summary["outcome"] == "lift_off" or (min_fz is not None and min_fz <= 0.0),
        "fallbacks": summary["fallbacks"],
        "replans": summary["replans"],
        "solve_time_p50_s": summary["solve_time_p50_s"],
        "solve_time_p95_s": summary["solve_time_p95_s"],
        "solve_time_max_s": summary["solve_time_max_s"],
        "obstacles": len(scenario.obstacles),
        "scenario": scenario.name,
        "worker": f"{socket.gethostname()}:{os.getpid()}",
    }


def run_task(scenario_toml: str, mode: str, speed: float, field: int, seed: int) -> dict:
    """Run one field in one mode; returns its row (see ``app.sweep.rows.COLUMNS``)."""
    scenario = parse(scenario_toml, f"field {field}", f"field_{field}")
    if scenario.start.speed != speed:
        raise ValueError(
            f"field {field}: the scenario starts at {scenario.start.speed}, not {speed}"
        )
    planner_mode, track = ("variable", False) if mode == STATIC else (mode, True)
    with _ONE_RUN_AT_A_TIME:
        summary = Simulation(scenario, planner_mode, track_motion=track).run()
    return row_from_summary({**summary, "mode": mode}, scenario, field, seed, speed)
