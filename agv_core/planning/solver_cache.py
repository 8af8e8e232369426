"""IPOPT solvers built once per shape and reused: a weight or U_threshold change is a parameter.

The key is (OCPShape, warm or cold options, the IPOPT options, the time cap, the symbolic
type): nothing that changes between replans. ``builds`` counts solver constructions. ``symbolic``
is "SX" (the default), "MX" or "MX+expand" (MX graph expanded to SX by nlpsol), kept for the
tuning measurements in docs/planner.md.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass

import casadi as ca

from agv_core.planning.ocp import MultiPhaseOCP, OCPShape
from agv_core.vehicle.params import VehicleParams


@dataclass(frozen=True)
class SolverKey:
    shape: OCPShape
    warm: bool
    ipopt: tuple[tuple[str, object], ...]
    max_wall_time: float
    symbolic: str = "SX"


class SolverCache:
    """OCPs by shape and their IPOPT solvers by ``SolverKey``, for one vehicle."""

    def __init__(self, vehicle: VehicleParams) -> None:
        self.vehicle = vehicle
        self.builds = 0
        self._ocps: dict[tuple[OCPShape, str], MultiPhaseOCP] = {}
        self._solvers: dict[SolverKey, ca.Function] = {}
        self._lock = threading.Lock()

    def ocp(self, shape: OCPShape, symbolic: str = "SX") -> MultiPhaseOCP:
        graph = "SX" if symbolic == "SX" else "MX"
        with self._lock:
            key = (shape, graph)
            if key not in self._ocps:
                self._ocps[key] = MultiPhaseOCP(shape, self.vehicle, graph)
            return self._ocps[key]

    def solver(self, key: SolverKey) -> ca.Function:
        ocp = self.ocp(key.shape, key.symbolic)
        with self._lock:
            if key not in self._solvers:
                self._solvers[key] = _build(ocp, key)
                self.builds += 1
            return self._solvers[key]


def _build(ocp: MultiPhaseOCP, key: SolverKey) -> ca.Function:
    ipopt = dict(key.ipopt)
    ipopt["max_wall_time"] = key.max_wall_time
    options = {
        "ipopt": ipopt,
        "print_time": False,
        "expand": key.symbolic != "MX",
        "error_on_fail": False,
    }
    return ca.nlpsol(f"ocp_{ocp.shape.n_phases}", "ipopt", ocp.nlp, options)
