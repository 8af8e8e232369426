"""IPOPT solvers built once per shape and reused: a weight or U_threshold change is a parameter.

The key is (OCPShape, warm or cold options, the IPOPT options, the cap and its budget, the
symbolic type, the code path): nothing that changes between replans. A cap in work seconds
becomes IPOPT's ``max_iter`` (``budget.iterations_within``), one in wall seconds its
``max_wall_time``. ``builds`` counts solver constructions. ``symbolic`` is "SX" (the default),
"MX" or "MX+expand" (MX graph expanded to SX by nlpsol), kept for comparison
(docs/decisions.md). ``codegen`` ("off", "on", "background", ``agv_core.codegen``) says
whether an SX solver evaluates its NLP functions interpreted or from a compiled library.
"""

from __future__ import annotations

import logging
import multiprocessing as mp
import threading
from dataclasses import dataclass
from pathlib import Path

import casadi as ca

from agv_core.codegen import Codegen, Libraries, nlp_functions
from agv_core.planning.background import compile_in_background, unrequested
from agv_core.planning.budget import Budget, iterations_within
from agv_core.planning.ocp import MultiPhaseOCP, OCPShape
from agv_core.vehicle.params import VehicleParams

LOG = logging.getLogger("agv_core.codegen")


@dataclass(frozen=True)
class SolverKey:
    shape: OCPShape
    warm: bool
    ipopt: tuple[tuple[str, object], ...]
    cap_s: float  # the most one solve may take, in seconds of ``budget``
    budget: Budget = "work"
    symbolic: str = "SX"
    codegen: Codegen = "off"

    @property
    def n_variables(self) -> int:
        return self.shape.n_variables

    @property
    def compiled(self) -> bool:
        """Whether this solver is meant to use compiled NLP functions."""
        return self.codegen != "off" and self.symbolic == "SX"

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
    """OCPs by shape and their IPOPT solvers by ``SolverKey``, for one vehicle.

    A key with ``codegen = "background"`` is served by an interpreted solver until its library
    is compiled (by a separate process), then by one that loads the library (``interim`` holds
    the keys still waiting, ``compiling`` the processes started).
    """

    def __init__(self, vehicle: VehicleParams, libraries: Libraries | None = None) -> None:
        self.vehicle = vehicle
        self.builds = 0
        self._libraries = libraries
        self._ocps: dict[tuple[OCPShape, str], MultiPhaseOCP] = {}
        self._solvers: dict[SolverKey, ca.Function] = {}
        self._library_paths: dict[OCPShape, Path] = {}
        self.interim: set[SolverKey] = set()
        self.loaded: set[SolverKey] = set()  # keys served from a compiled library
        self.compiling: list = []  # background compiling processes
        self._lock = threading.RLock()

    @property
    def libraries(self) -> Libraries:
        """The compiled libraries (made on first use: finding the compiler runs it once)."""
        with self._lock:
            if self._libraries is None:
                self._libraries = Libraries()
            return self._libraries

    def ocp(self, shape: OCPShape, symbolic: str = "SX") -> MultiPhaseOCP:
        graph = "SX" if symbolic == "SX" else "MX"
        with self._lock:
            key = (shape, graph)
            if key not in self._ocps:
                self._ocps[key] = MultiPhaseOCP(shape, self.vehicle, graph)
            return self._ocps[key]

    def library_path(self, shape: OCPShape) -> Path:
        with self._lock:
            if shape not in self._library_paths:
                self._library_paths[shape] = self.libraries.path_of(
                    _library_name(shape), self.ocp(shape).nlp
                )
            return self._library_paths[shape]

    def prepare(self, keys: list[SolverKey]) -> None:
        """Make the libraries of these keys' shapes: now ("on", on all cores, the C source
        generated here) or in a background process ("background")."""
        for mode in ("on", "background"):
            shapes = list(dict.fromkeys(k.shape for k in keys if k.compiled and k.codegen == mode))
            missing = [s for s in shapes if not self.libraries.ready(self.library_path(s))]
            if not missing or not self.libraries.available:
                continue
            if mode == "on":
                self.libraries.compile_now(
                    [(self.library_path(s), self._generator(s)) for s in missing]
                )
            else:
                self._request(missing)

    def _request(self, shapes: list[OCPShape]) -> None:
        """Start a background process compiling these shapes (each shape once)."""
        # A worker process (a daemon) may not start processes: it waits for its parent's.
        if not self.libraries.available or mp.current_process().daemon:
            return
        shapes = unrequested(self.vehicle, shapes, self.libraries.folder)
        if shapes:
            names = [_library_name(s) for s in shapes]
            try:
                process = compile_in_background(self.libraries, self.vehicle, shapes, names)
            except OSError as error:
                LOG.warning("agv-mpc: no background compile (%s): interpreted", error)
                return
            self.compiling.append(process)

    def wait(self) -> None:
        """Wait for the background compiles (benches, tests)."""
        for process in self.compiling:
            process.join()

    def solver(self, key: SolverKey) -> ca.Function:
        ocp = self.ocp(key.shape, key.symbolic)
        with self._lock:
            found = self._solvers.get(key)
            if found is not None and key not in self.interim:
                return found
            if key.compiled:
                path = self.library_path(key.shape)
                if self.libraries.ready(path):
                    return self._keep(key, _build(ocp, key, path), loaded=True)
                if found is not None:  # still compiling in the background
                    if self.compiling and not any(p.is_alive() for p in self.compiling):
                        self.interim.discard(key)  # the compile failed: stay interpreted
                    return found
                if key.codegen == "on" and self.libraries.available:
                    self.libraries.compile_now([(path, self._generator(key.shape))])
                    if self.libraries.ready(path):
                        return self._keep(key, _build(ocp, key, path), loaded=True)
            solver = self._keep(key, _build(ocp, key))
            if key.compiled and key.codegen == "background" and self.libraries.available:
                self._request([key.shape])
                self.interim.add(key)
            return solver

    def _keep(self, key: SolverKey, solver: ca.Function, loaded: bool = False) -> ca.Function:
        self._solvers[key] = solver
        self.builds += 1
        self.interim.discard(key)
        if loaded:
            self.loaded.add(key)
        return solver

    def _generator(self, shape: OCPShape) -> list[ca.Function]:
        """The functions of an nlpsol of this shape's NLP, to generate their C source."""
        return nlp_functions(ca.nlpsol("generate", "ipopt", self.ocp(shape).nlp, {"expand": True}))


def _library_name(shape: OCPShape) -> str:
    return f"ocp_{shape.n_phases}x{shape.intervals}x{shape.degree}_l{shape.n_lines}"


def _build(ocp: MultiPhaseOCP, key: SolverKey, library: Path | None = None) -> ca.Function:
    options = {
        "ipopt": key.ipopt_options(),
        "print_time": False,
        "error_on_fail": False,
    }
    name = f"ocp_{ocp.shape.n_phases}"
    if library is not None:
        return ca.nlpsol(name, "ipopt", str(library), options)
    return ca.nlpsol(name, "ipopt", ocp.nlp, options | {"expand": key.symbolic != "MX"})
