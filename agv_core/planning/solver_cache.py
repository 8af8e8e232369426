"""NLP solvers built once per shape and reused: a weight or U_threshold change is a parameter.

The key is (OCPShape, warm or cold options, the IPOPT options, the cap and its budget, the
symbolic type, the code path, the solver): nothing that changes between replans. ``solver``
"ipopt" solves the OCP's NLP with IPOPT; "fatrop" solves the same NLP stage by stage with FATROP
(``agv_core.planning.stages``, always from the SX graph), called with the same arguments.
A cap in work seconds becomes the solver's ``max_iter`` (``budget.iterations_within``), one in
wall seconds IPOPT's ``max_wall_time``. ``builds`` counts solver constructions. ``symbolic`` is
"SX" (the default), "MX" or "MX+expand" (MX graph expanded to SX by nlpsol), kept for
comparison (docs/decisions.md). ``codegen`` ("off", "on", "background", ``agv_core.codegen``) says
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
from agv_core.planning.settings import Solver as SolverName
from agv_core.planning.stages import FatropSolver, StagedOCP, fatrop_options
from agv_core.vehicle.params import VehicleParams

LOG = logging.getLogger("agv_core.codegen")
FATROP_FEASIBLE_TOL = 1e-4  # without a constr_viol_tol among the options
Solver = ca.Function | FatropSolver  # what ``SolverCache.solver`` hands out


@dataclass(frozen=True)
class SolverKey:
    shape: OCPShape
    warm: bool
    ipopt: tuple[tuple[str, object], ...]
    cap_s: float  # the most one solve may take, in seconds of ``budget``
    budget: Budget = "work"
    symbolic: str = "SX"
    codegen: Codegen = "off"
    solver: SolverName = "ipopt"

    @property
    def n_variables(self) -> int:
        return self.shape.n_variables

    @property
    def compiled(self) -> bool:
        """Whether this solver is meant to use compiled NLP functions."""
        return self.codegen != "off" and (self.symbolic == "SX" or self.solver == "fatrop")

    def ipopt_options(self) -> dict[str, object]:
        """The IPOPT options with the cap: ``max_iter`` (work) or ``max_wall_time`` (wall)."""
        ipopt = dict(self.ipopt)
        if self.budget == "wall":
            ipopt["max_wall_time"] = self.cap_s
        else:
            most = iterations_within(self.n_variables, self.cap_s)
            ipopt["max_iter"] = min(int(ipopt.get("max_iter", most)), most)
        return ipopt

    def fatrop_options(self) -> dict[str, object]:
        """FATROP's options: the IPOPT options it has a counterpart for, the same max_iter."""
        return fatrop_options(self.ipopt_options(), self.warm)

    @property
    def library_key(self) -> tuple[SolverName, OCPShape]:
        """What a compiled library is made for: IPOPT and FATROP solve different NLP forms."""
        return (self.solver, self.shape)


class SolverCache:
    """OCPs by shape and their solvers by ``SolverKey``, for one vehicle.

    A key with ``codegen = "background"`` is served by an interpreted solver until its library
    is compiled (by a separate process), then by one that loads the library (``interim`` holds
    the keys still waiting, ``compiling`` the processes started). FATROP's libraries are
    compiled with ``codegen = "on"`` only; with "background" FATROP stays interpreted.
    """

    def __init__(self, vehicle: VehicleParams, libraries: Libraries | None = None) -> None:
        self.vehicle = vehicle
        self.builds = 0
        self._libraries = libraries
        self._ocps: dict[tuple[OCPShape, str], MultiPhaseOCP] = {}
        self._staged: dict[OCPShape, StagedOCP] = {}
        self._solvers: dict[SolverKey, Solver] = {}
        self._library_paths: dict[tuple[SolverName, OCPShape], Path] = {}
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

    def staged(self, shape: OCPShape) -> StagedOCP:
        """The shape's NLP stage by stage, for FATROP (from the SX graph)."""
        with self._lock:
            if shape not in self._staged:
                self._staged[shape] = StagedOCP(self.ocp(shape))
            return self._staged[shape]

    def library_path(self, shape: OCPShape, solver: SolverName = "ipopt") -> Path:
        with self._lock:
            key = (solver, shape)
            if key not in self._library_paths:
                nlp = self.staged(shape).nlp if solver == "fatrop" else self.ocp(shape).nlp
                self._library_paths[key] = self.libraries.path_of(_library_name(shape, solver), nlp)
            return self._library_paths[key]

    def prepare(self, keys: list[SolverKey]) -> None:
        """Make the libraries of these keys' shapes: now ("on", on all cores, the C source
        generated here) or in a background process ("background", IPOPT's only)."""
        for mode in ("on", "background"):
            wanted = [k.library_key for k in keys if k.compiled and k.codegen == mode]
            if mode == "background":
                wanted = [(solver, shape) for solver, shape in wanted if solver == "ipopt"]
            wanted = list(dict.fromkeys(wanted))
            missing = [w for w in wanted if not self.libraries.ready(self.library_path(w[1], w[0]))]
            if not missing or not self.libraries.available:
                continue
            if mode == "on":
                self.libraries.compile_now(
                    [(self.library_path(sh, so), self._generator(sh, so)) for so, sh in missing]
                )
            else:
                self._request([shape for _, shape in missing])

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

    def solver(self, key: SolverKey) -> Solver:
        if key.solver == "fatrop":
            return self._fatrop(key)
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

    def _fatrop(self, key: SolverKey) -> FatropSolver:
        """FATROP on the staged NLP; with ``codegen = "on"`` from its own compiled library."""
        with self._lock:
            found = self._solvers.get(key)
            if found is not None:
                return found
            staged = self.staged(key.shape)
            library = None
            if key.compiled and key.codegen == "on" and self.libraries.available:
                path = self.library_path(key.shape, "fatrop")
                if not self.libraries.ready(path):
                    self.libraries.compile_now([(path, self._generator(key.shape, "fatrop"))])
                library = str(path) if self.libraries.ready(path) else None
            solver = FatropSolver(staged, key.fatrop_options(), _feasible_tol(key), library)
            return self._keep(key, solver, loaded=library is not None)

    def _keep(self, key: SolverKey, solver: Solver, loaded: bool = False) -> Solver:
        self._solvers[key] = solver
        self.builds += 1
        self.interim.discard(key)
        if loaded:
            self.loaded.add(key)
        return solver

    def _generator(self, shape: OCPShape, solver: SolverName = "ipopt") -> list[ca.Function]:
        """The functions of an nlpsol of this shape's NLP, to generate their C source."""
        if solver == "fatrop":
            staged = self.staged(shape)
            options = {**staged.structure.options(), "print_time": False}
            return nlp_functions(ca.nlpsol("generate", "fatrop", staged.nlp, options))
        return nlp_functions(ca.nlpsol("generate", "ipopt", self.ocp(shape).nlp, {"expand": True}))


def _library_name(shape: OCPShape, solver: SolverName = "ipopt") -> str:
    prefix = "fatrop" if solver == "fatrop" else "ocp"
    return f"{prefix}_{shape.n_phases}x{shape.intervals}x{shape.degree}_l{shape.n_lines}"


def _feasible_tol(key: SolverKey) -> float:
    """The constraint violation up to which a FATROP solve that reports success counts as
    converged: IPOPT's ``constr_viol_tol`` of the key's options."""
    return float(dict(key.ipopt).get("constr_viol_tol", FATROP_FEASIBLE_TOL))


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
