"""IPOPT solvers built once per shape and reused: a weight or U_threshold change is a parameter.

The key is (OCPShape, warm or cold options, the IPOPT options, the cap and its budget, the
symbolic type): nothing that changes between replans. A cap in work seconds becomes IPOPT's
``max_iter`` (``budget.iterations_within``), one in wall seconds its ``max_wall_time``.
``builds`` counts solver constructions. ``symbolic`` is "SX" (the default), "MX" or "MX+expand"
(MX graph expanded to SX by nlpsol), kept for comparison (docs/decisions.md).
"""

from __future__ import annotations

import threading
from dataclasses import dataclass

import casadi as ca

from agv_core.planning.budget import Budget, iterations_within
from agv_core.planning.ocp import MultiPhaseOCP, OCPShape
from agv_core.vehicle.params import VehicleParams


@dataclass(frozen=True)
class SolverKey:
    shape: OCPShape
    warm: bool
    ipopt: tuple[tuple[str, object], ...]
    cap_s: float  # the most one solve may take, in seconds of ``budget``
    budget: Budget = "work"
    symbolic: str = "SX"

    @property
    def n_variables(self) -> int:
        return self.shape.n_variables

    def ipopt_options(self) -> dict[str, object]:
        """The IPOPT options with the cap: ``max_iter`` (work) or ``max_wall_time`` (wall)."""
        ipopt = dict(self.ipopt)
        if self.budget == "wall":
            ipopt["max_wall_time"] = self.cap_s
        else:
            most = iterations_within(self.n_variables, self.cap_s)
            ipopt["max_iter"] = min(int(ipopt.get("max_iter", most)), most)
        return ipopt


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
    options = {
        "ipopt": key.ipopt_options(),
        "print_time": False,
        "expand": key.symbolic != "MX",
        "error_on_fail": False,
    }
    return ca.nlpsol(f"ocp_{ocp.shape.n_phases}", "ipopt", ocp.nlp, options)
