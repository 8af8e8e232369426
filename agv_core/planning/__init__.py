"""planning stage of the pipeline (paper Fig. 1): the control-commands generator.

One multi-phase OCP (paper Eq. 1-13, cost Eq. 26-31) per candidate sub-region sequence,
transcribed by Legendre-Gauss-Radau (hp) collocation and solved by IPOPT; the comparator executes
the cheapest successful plan for t_exec, and a fallback keeps the truck going when none succeeds.
See docs/planner.md.
"""

import importlib
from typing import Any

# Each public name and its module, imported on first use: reading a scenario file must not
# wait for CasADi and SciPy.
_HOMES = {
    "Candidate": "agv_core.planning.plan",
    "Commands": "agv_core.planning.plan",
    "ConvexRegion": "agv_core.planning.halfplanes",
    "Goal": "agv_core.planning.plan",
    "HPMesh": "agv_core.planning.collocation",
    "HalfPlaneRegion": "agv_core.planning.halfplanes",
    "LGRRule": "agv_core.planning.collocation",
    "MultiPhaseOCP": "agv_core.planning.ocp",
    "OCPBounds": "agv_core.planning.ocp",
    "OCPParameters": "agv_core.planning.ocp",
    "OCPShape": "agv_core.planning.ocp",
    "Plan": "agv_core.planning.plan",
    "Planner": "agv_core.planning.planner",
    "PlannerSettings": "agv_core.planning.settings",
    "PlanningState": "agv_core.planning.plan",
    "ProcessExecutor": "agv_core.planning.executor",
    "SafeRegionTest": "agv_core.planning.halfplanes",
    "SerialExecutor": "agv_core.planning.executor",
    "SolverCache": "agv_core.planning.solver_cache",
    "SolverKey": "agv_core.planning.solver_cache",
    "Trajectory": "agv_core.planning.plan",
    "Weights": "agv_core.planning.settings",
    "choose": "agv_core.planning.planner",
    "horizon_floor": "agv_core.planning.settings",
    "lgr_nodes": "agv_core.planning.collocation",
    "lgr_weights": "agv_core.planning.collocation",
    "union_test": "agv_core.planning.halfplanes",
}


def __getattr__(name: str) -> Any:
    if name not in _HOMES:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    return getattr(importlib.import_module(_HOMES[name]), name)


__all__ = sorted(_HOMES)
