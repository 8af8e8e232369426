"""What a scenario may ask for: the bounds the loader checks before anything is built.

Every bound keeps a run within seconds of start-up and within memory: a file of 10^7 LIDAR
rays, 10^5 obstacles or a mesh of 10^6 intervals is refused when it is read, in well under a
second, instead of running for minutes or allocating terabytes. The bounds are generous for
real fields (the shipped scenarios use a small fraction of each). docs/scenarios.md lists them.
"""

from __future__ import annotations

from dataclasses import dataclass

from agv_core.vehicle.params import VehicleParams


@dataclass(frozen=True)
class ScenarioLimits:
    """Bounds on a scenario file (lengths in m, angles in deg, speeds in m/s, times in s)."""

    file_bytes: int = 2 * 1024 * 1024
    nesting: int = 8  # tables and arrays inside one another
    name_chars: int = 200
    coordinate: float = 1.0e6  # |x|, |y| of the start, the goal, vertices and circle centres
    angle_deg: float = 3600.0  # |heading|, |approach|
    speed: float = VehicleParams().U_max  # the start speed
    length: float = 1.0e4  # a circle's radius, the goal's tolerance
    obstacle_speed: float = 50.0  # |velocity| of a moving obstacle
    obstacles: int = 2000
    vertices: int = 1000  # of one polygon
    total_vertices: int = 50_000
    lidar_range: float = 1000.0
    lidar_rays: int = 7201  # 0.05 deg over the full circle
    # rays x vertices in all: a scan pairs each edge with the rays across it, so a fine LIDAR
    # over a field of many long edges costs their product (1e7: about a second per scan)
    lidar_work: float = 1.0e7
    max_time: float = 3600.0
    planner_value: float = 1.0e6  # |any other number in [planner]|
    solve_cap: float = 60.0  # solve_time_cap, warm_solve_time_cap, step_time_cap
    horizon: float = 100.0  # T_p_min, T_p_max
    t_exec: float = 10.0
    t_exec_min: float = 0.1  # at least a few of the plant's 20 ms control periods
    mesh: int = 20  # intervals and degree of a phase's mesh
    mesh_nodes: int = 400  # max_total_nodes
    phases: int = 20  # max_phases
    lines: int = 64  # max_lines: half-planes per sub-region
    samples: int = 10_001  # points of a plan sampled for the comparator
    sequences: int = 1000  # max_sequences
    body_circles: int = 12  # circles of the body footprint: 16 rows per node each


LIMITS = ScenarioLimits()

# [planner] integer settings and the limit that bounds each
INTEGER_LIMITS = {
    "intervals": LIMITS.mesh,
    "degree": LIMITS.mesh,
    "coarse_intervals": LIMITS.mesh,
    "coarse_degree": LIMITS.mesh,
    "max_total_nodes": LIMITS.mesh_nodes,
    "max_phases": LIMITS.phases,
    "max_lines": LIMITS.lines,
    "samples": LIMITS.samples,
    "max_sequences": LIMITS.sequences,
    "body_circles": LIMITS.body_circles,
    "prune_round": LIMITS.sequences,
}

# [planner] times and the limit that bounds each [s]
TIME_LIMITS = {
    "solve_time_cap": LIMITS.solve_cap,
    "warm_solve_time_cap": LIMITS.solve_cap,
    "step_time_cap": LIMITS.solve_cap,
    "T_p_min": LIMITS.horizon,
    "T_p_max": LIMITS.horizon,
    "t_exec": LIMITS.t_exec,
}
