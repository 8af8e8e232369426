"""planning stage of the pipeline (paper Fig. 1): the control-commands generator.

One multi-phase OCP (paper Eq. 1-13, cost Eq. 26-31) per candidate sub-region sequence,
transcribed by Legendre-Gauss-Radau (hp) collocation and solved by IPOPT; the comparator executes
the cheapest successful plan for t_exec, and a fallback keeps the truck going when none succeeds.
See docs/planner.md.
"""

from agv_core.planning.collocation import HPMesh, LGRRule, lgr_nodes, lgr_weights
from agv_core.planning.executor import ProcessExecutor, SerialExecutor
from agv_core.planning.halfplanes import ConvexRegion, HalfPlaneRegion, SafeRegionTest, union_test
from agv_core.planning.ocp import MultiPhaseOCP, OCPBounds, OCPParameters, OCPShape
from agv_core.planning.plan import Candidate, Commands, Goal, Plan, PlanningState, Trajectory
from agv_core.planning.planner import Planner, choose
from agv_core.planning.settings import PlannerSettings, Weights, horizon_floor
from agv_core.planning.solver_cache import SolverCache, SolverKey

__all__ = [
    "Candidate",
    "Commands",
    "ConvexRegion",
    "Goal",
    "HPMesh",
    "HalfPlaneRegion",
    "LGRRule",
    "MultiPhaseOCP",
    "OCPBounds",
    "OCPParameters",
    "OCPShape",
    "Plan",
    "Planner",
    "PlannerSettings",
    "PlanningState",
    "ProcessExecutor",
    "SafeRegionTest",
    "SerialExecutor",
    "SolverCache",
    "SolverKey",
    "Trajectory",
    "Weights",
    "choose",
    "horizon_floor",
    "lgr_nodes",
    "lgr_weights",
    "union_test",
]
