"""Cost weights and planner settings (paper Eq. 11-13, 26-31; docs/vehicle.md, Parameters).

Every field that the OCP sees as an NLP parameter (the weights, U_threshold, R_lidar) can change
between solves without rebuilding a solver; the shape fields (nodes, intervals, padded line count,
IPOPT options) select a cached solver.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal

from agv_core.checks import (
    require_finite,
    require_non_negative,
    require_ordered,
    require_positive,
)
from agv_core.codegen import CODEGEN_MODES, Codegen
from agv_core.planning.budget import BUDGETS, Budget
from agv_core.planning.footprint import FOOTPRINTS, Footprint
from agv_core.vehicle.params import VehicleParams
from agv_core.vehicle.planning_model import LOW_SPEED_MODELS, LowSpeedBlend, LowSpeedModel

Mode = Literal["variable", "constant"]
PAPER_MODEL_U_FLOOR = 1.0  # [m/s]: below it the paper's model makes OCPs fail (docs/planner.md)
Solver = Literal["ipopt", "fatrop"]
SOLVERS: tuple[Solver, ...] = ("ipopt", "fatrop")


@dataclass(frozen=True)
class Weights:
    """Relative weights of the cost, paper Eq. (26) and (29)-(31).

    ``w_goal`` multiplies s_T/s_0 (1 in the paper); ``a``, ``b`` shape the tanh lift-off penalty
    of I1 (Eq. 29); ``w_delta``, ``w_s``, ``w_J`` are the inner weights of I3 (Eq. 31).
    ``w_slack`` is not in the paper: the L1 penalty per metre of sub-region violation at a state
    node (the sub-region inequalities are soft, see docs/planner.md).
    """

    w_goal: float = 1.0
    w_psi: float = 0.01
    w_t: float = 0.05
    w_I1: float = 0.1
    w_I2: float = 1e-5
    w_I3: float = 1.0
    w_delta: float = 0.1
    w_s: float = 1.0
    w_J: float = 0.01
    a: float = 1300.0
    b: float = 100.0
    w_slack: float = 100.0

    def __post_init__(self) -> None:
        require_finite(self)
        require_positive(self, "b")
        require_non_negative(
            self, "w_goal", "w_psi", "w_t", "w_I1", "w_I2", "w_I3", "w_delta", "w_s", "w_J"
        )
        require_positive(self, "w_slack")

    def as_tuple(self) -> tuple[float, ...]:
        return tuple(getattr(self, name) for name in WEIGHT_NAMES)


WEIGHT_NAMES = (
    "w_goal", "w_psi", "w_t", "w_I1", "w_I2", "w_I3", "w_delta", "w_s", "w_J", "a", "b", "w_slack",
)  # fmt: skip


def default_ipopt_options() -> dict[str, object]:
    """IPOPT options of the planner (the choices: docs/decisions.md)."""
    return {
        "tol": 1e-4,
        "acceptable_tol": 1e-2,
        "acceptable_iter": 5,
        "constr_viol_tol": 1e-4,
        "max_iter": 300,
        "linear_solver": "mumps",
        "mu_strategy": "monotone",
        "print_level": 0,
        "sb": "yes",
        "option_file_name": "",  # never read an ipopt.opt from the working directory
    }


def default_warm_options() -> dict[str, object]:
    """IPOPT options added to a warm-started solve."""
    return {
        "warm_start_init_point": "yes",
        "mu_init": 1e-5,
        "warm_start_bound_push": 1e-6,
        "warm_start_slack_bound_push": 1e-6,
        "warm_start_mult_bound_push": 1e-6,
    }


INTEGER_FIELDS = (
    "intervals", "degree", "coarse_intervals", "coarse_degree", "max_lines", "samples",
    "max_total_nodes", "max_phases", "body_circles", "prune_round",
)  # fmt: skip


@dataclass(frozen=True)
class PlannerSettings:
    """What the planner solves and how (paper Eq. 11-13; Section 4 for R_lidar and t_exec).

    - ``mode``: "variable" (the paper: speed and steering) or "constant" (U fixed at its initial
      value, a_x = J_x = 0, steering only: the authors' earlier algorithm).
    - ``U_threshold``: terminal speed bound, Eq. (11). ``R_lidar``: terminal range, Eq. (12).
    - ``T_p_min``, ``T_p_max``: horizon bounds, Eq. (13). The floor actually used at a step
      follows the stopping distance and the LIDAR range (``horizon_floor``): with the paper's
      weights the horizon sits on its floor whenever w_t s_0 > U, and a horizon that collapsed
      to a short floor made a prototype infeasible in front of an obstacle.
    - ``range_share``: the floor makes the plan reach at least this share of R_lidar at the
      initial speed.
    - ``T_phase_min``: the smallest phase duration (T_{i-1} < T_i, Eq. 13).
    - ``U_floor``: plans that start below U_high = 4 m/s start at and keep at least this speed
      (``speed_floor``); the blended model is regular at U = 0, and 0.1 m/s lets a plan creep
      0.9 m in a 9 s horizon. The paper's 3-DoF model is singular at standstill (slip angles
      atan((V + L_f r)/U)), so with ``low_speed_model`` "none", and for plans that start
      faster, the floor is at least ``PAPER_MODEL_U_FLOOR`` = 1 m/s (the faster starts keep
      the paper's floor: IPOPT's barrier sees the bound at every node, and with 0.1 m/s a run
      at 6-8 m/s took other iterates and failed, docs/decisions.md). Stopping is the braking
      fallback's job.
    - ``walking_steer_rate_deg``: the steering-rate bound, Eq. (7), of a step that starts below
      U_high = 4 m/s with the kinematic blend (``steer_rate``), in place of the truck's s_max
      (5 deg/s). The yaw rate U tan(delta)/L changes at about (U/L) s_f: 20 deg/s at 4 m/s is
      0.42 rad/s^2, what 5 deg/s gives at 16 m/s; at walking speed a 5 m kerb needs the wheels
      near full lock within a few metres, 6 s away at 5 deg/s. The plant's actuator turns at
      up to 30 deg/s (``plant.params``). Faster starts keep s_max.
    - ``low_speed_model``: the planning model's lateral rows at walking speed
      (``planning_model.LowSpeedBlend``): "kinematic" (the default) the kinematic bicycle up to
      1 m/s, blended into the paper's Eq. (14) up to 4 m/s and the paper's alone from there;
      "none" the paper's model at every speed (docs/planner.md, "Walking speed").
    - ``intervals`` x ``degree``: the hp mesh of every phase (1 x n is pure pseudospectral) of
      a step that starts below ``coarse_speed``; ``coarse_intervals`` x ``coarse_degree`` at
      and above it. At speed the lift-off bound keeps the path's curvature small (a_y / U^2),
      and the coarser mesh follows it with half the variables: IPOPT gets through twice the
      iterations within the cap (docs/decisions.md). Set ``coarse_speed`` above
      U_max for one mesh. With many phases the degree drops so that phases x intervals x
      degree stays within ``max_total_nodes`` (at least 3 points per interval). A sequence
      longer than ``max_phases`` is cut to its first ``max_phases`` sub-regions.
    - ``max_lines``: half-planes per sub-region after padding (a sub-region with more lines
      selects a solver with a larger padded count).
    - ``t_exec``: execution horizon.
    - ``budget``: what the caps count. "work" (the default): IPOPT iterations weighed by the
      NLP's size, in seconds of the reference machine (``agv_core.planning.budget``), so the
      same input gives the same plan on any machine; "wall": wall-clock seconds, for studying
      real-time effects. ``solve_time_cap``: the cap of one OCP started with cold IPOPT
      options, ``warm_solve_time_cap`` of a warm-started one (these converge in a few
      iterations); ``step_time_cap``: all candidates of one step (the 0.5 s replanning period
      with margin).
    - ``warm_start``: start from the previous step's solutions; ``warm_start_duals``: for the
      candidate that continues the executed plan, warm-start IPOPT too (``ipopt_warm`` options
      and the previous multipliers);
      ``guess_tolerance``: a previous solution is used only if it leaves the new sub-regions by
      at most this [m].
    - ``prune``: skip the solve of a candidate whose lower bound on J (``agv_core.planning.
      bound``) is above the cost of a usable candidate already solved: the continuation of the
      executed plan is solved first, then the others by ascending bound, ``prune_round`` at a
      time, the bound checked between rounds (the plan depends on ``prune_round``, never on
      the number of workers; docs/planner.md, "Pruning").
    - ``codegen``: how IPOPT evaluates the NLP's functions (``agv_core.codegen``):
      "off" interpreted; "on" compiled C, each shape's library compiled before the run starts
      (``Planner.warm_up``) or before its first solve, and cached on disk; "background" the
      same library compiled in a background thread while interpreted functions serve (the web
      app). The plans do not depend on it (docs/decisions.md).
    - ``solver``: the NLP solver of the OCPs. "ipopt" (the default; MUMPS for the linear
      algebra) or "fatrop" (experimental), a structure-exploiting interior-point method that
      solves the same NLP stage by stage (``agv_core.planning.stages``). FATROP takes the
      ``ipopt`` options it has a counterpart for (tolerances, max_iter, mu_init) and needs
      ``budget = "work"``: it has no wall-clock cap. On the bench's drive it converges less
      often than IPOPT and on one OCP does not return (docs/performance.md).
    - ``max_region_violation``: a solution whose soft sub-region constraints are violated by more
      than this [m] at a node is not a success.
    - ``footprint``: what the sub-regions keep (``agv_core.planning.footprint``). "point"
      (the default, the paper's Eq. 4 and 22): the front axle point, the processor's margin
      covering half the truck's width; "body": ``body_circles`` circles along the body that
      cover its rectangle, each centre in shrunk sub-region rows, so the whole body keeps the
      margin's buffer from the seen obstacles (docs/planner.md, "Footprint").
    - ``stop_decel_share``: a sequence that ends in a sub-region closed by a seen obstacle must
      end where the truck can brake to rest before that obstacle, braking at this share of
      the smallest |a_x,min| of the envelope (Eq. 9; 3.56 m/s^2 at rest), ramped up at J_max.
    - ``w_I2_approach``: on the final approach (``planning.approach``: within R_lidar of the
      target, heading and bearing to it within ``approach_cone_deg`` of phi_g) I2 (Eq. 30) is
      weighted at least this, and the aim point lies on the target's approach line; 0 (the
      default, the paper) leaves w_I2 as it is. Converted roads set it: their goals are a
      lane wide (docs/planner.md, "The final approach").
    - ``U_turn``: during a sharp turn onto the target's approach line (``planning.turn``: a
      side road ahead) the plans end no faster than this [m/s] and short of the corner, and the
      closed loop offers a corridor round it; 0 (the default, the paper) never. Converted roads
      set it (docs/planner.md, "Turning at an intersection").
    """

    mode: Mode = "variable"
    U_threshold: float = 20.0
    R_lidar: float = 100.0
    T_p_min: float = 2.0
    range_share: float = 0.5
    T_p_max: float = 10.0
    T_phase_min: float = 0.01
    U_floor: float = 0.1
    intervals: int = 3
    degree: int = 5
    coarse_speed: float = 18.0
    coarse_intervals: int = 2
    coarse_degree: int = 4
    max_total_nodes: int = 40
    max_phases: int = 6
    max_lines: int = 8
    t_exec: float = 0.5
    budget: Budget = "work"
    codegen: Codegen = "off"
    solver: Solver = "ipopt"
    solve_time_cap: float = 0.2
    warm_solve_time_cap: float = 0.1
    step_time_cap: float = 0.45
    max_region_violation: float = 0.25
    stop_decel_share: float = 0.5
    footprint: Footprint = "point"
    low_speed_model: LowSpeedModel = "kinematic"
    walking_steer_rate_deg: float = 20.0
    body_circles: int = 3
    warm_start: bool = True
    guess_tolerance: float = 1.0
    warm_start_duals: bool = True
    prune: bool = True
    prune_round: int = 1
    samples: int = 101
    w_I2_approach: float = 0.0
    approach_cone_deg: float = 30.0
    U_turn: float = 0.0
    weights: Weights = field(default_factory=Weights)
    ipopt: tuple[tuple[str, object], ...] = tuple(default_ipopt_options().items())
    ipopt_warm: tuple[tuple[str, object], ...] = tuple(default_warm_options().items())

    def __post_init__(self) -> None:
        require_finite(self)
        if self.mode not in ("variable", "constant"):
            raise ValueError(
                f"PlannerSettings.mode must be 'variable' or 'constant', got {self.mode!r}"
            )
        if self.budget not in BUDGETS:
            raise ValueError(
                f"PlannerSettings.budget must be 'work' or 'wall', got {self.budget!r}"
            )
        if self.codegen not in CODEGEN_MODES:
            choices = "'off', 'on' or 'background'"
            raise ValueError(f"PlannerSettings.codegen must be {choices}, got {self.codegen!r}")
        if self.solver not in SOLVERS:
            raise ValueError(
                f"PlannerSettings.solver must be 'ipopt' or 'fatrop', got {self.solver!r}"
            )
        if self.footprint not in FOOTPRINTS:
            raise ValueError(
                f"PlannerSettings.footprint must be 'point' or 'body', got {self.footprint!r}"
            )
        if self.low_speed_model not in LOW_SPEED_MODELS:
            raise ValueError(
                "PlannerSettings.low_speed_model must be 'kinematic' or 'none', "
                f"got {self.low_speed_model!r}"
            )
        if self.solver == "fatrop" and self.budget == "wall":
            raise ValueError(
                "PlannerSettings.solver 'fatrop' needs budget 'work': FATROP has no "
                "wall-clock cap (max_wall_time)"
            )
        require_positive(
            self, "U_threshold", "R_lidar", "T_p_min", "range_share", "T_phase_min", "t_exec",
            "solve_time_cap", "warm_solve_time_cap", "step_time_cap", "max_region_violation",
            "guess_tolerance", "stop_decel_share", "walking_steer_rate_deg",
        )  # fmt: skip
        require_ordered(self, "T_p_min", "T_p_max")
        for name in INTEGER_FIELDS:
            value = getattr(self, name)
            if value != int(value) or value < 1:
                raise ValueError(f"PlannerSettings.{name} must be an integer >= 1, got {value!r}")
            object.__setattr__(self, name, int(value))
        for name in ("degree", "coarse_degree"):
            if getattr(self, name) < 2:
                raise ValueError(f"PlannerSettings.{name} must be >= 2, got {getattr(self, name)}")
        require_non_negative(self, "coarse_speed", "w_I2_approach", "U_turn")
        if not 0.0 < self.approach_cone_deg <= 90.0:
            raise ValueError(
                "PlannerSettings.approach_cone_deg must be in (0, 90], "
                f"got {self.approach_cone_deg!r}"
            )

    def walking(self, start_speed: float) -> bool:
        """Whether a step from ``start_speed`` gets the walking-speed bounds: a start below
        U_high (4 m/s) with the kinematic blend."""
        return self.low_speed_model == "kinematic" and start_speed < LowSpeedBlend().U_high

    def speed_floor(self, start_speed: float) -> float:
        """The lowest planned speed of a step from ``start_speed``: ``U_floor`` for a walking
        step, else at least ``PAPER_MODEL_U_FLOOR``."""
        if self.walking(start_speed):
            return self.U_floor
        return max(self.U_floor, PAPER_MODEL_U_FLOOR)

    def steer_rate(self, start_speed: float, vehicle: VehicleParams) -> float:
        """The steering-rate bound of a step from ``start_speed`` [rad/s]:
        ``walking_steer_rate_deg`` for a walking step, else the truck's s_max."""
        if self.walking(start_speed):
            return math.radians(self.walking_steer_rate_deg)
        return vehicle.s_max


def horizon_floor(U0: float, a_x_min_at_U0: float, settings: PlannerSettings) -> float:
    """Lower horizon bound of one step, Eq. (13): the plan reaches past the stopping distance
    and into the LIDAR range.

    max(T_p_min, t_exec + d_stop/U0, range_share R_lidar/U0), d_stop = U0^2/(2 |a_x,min(U0)|):
    at the initial speed the plan covers the executed part plus the stopping distance, and a
    share of the range (2.8 s at 20 m/s, 5 s at 10 m/s with the defaults), capped below T_p_max.
    A strong w_t then cannot collapse the horizon in front of an obstacle.
    """
    U0 = max(U0, 0.1)
    cover_stop = settings.t_exec + U0 / (2.0 * max(abs(a_x_min_at_U0), 1e-3))
    cover_range = settings.range_share * settings.R_lidar / U0
    floor = max(settings.T_p_min, cover_stop, cover_range)
    return min(floor, 0.9 * settings.T_p_max)


def ipopt_dict(settings: PlannerSettings, warm: bool) -> dict[str, object]:
    options = dict(settings.ipopt)
    if warm:
        options.update(settings.ipopt_warm)
    return options
