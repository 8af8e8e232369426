"""Compiling libraries in a separate, low-priority process (``codegen = "background"``).

The process builds the OCPs of the given shapes itself, generates their C source and compiles
it into the cache folder, one after the other on one core, at the lowest CPU priority: the
planner's process keeps its core and never shares a CasADi object with another thread. A
library appears under its final name only when complete (``Libraries._compile``). The plant's
step compiles the same way in ``agv_core.plant.background``.
"""

from __future__ import annotations

import multiprocessing as mp
from multiprocessing.process import BaseProcess
from pathlib import Path

import casadi as ca

from agv_core.codegen import Libraries, detach, nlp_functions
from agv_core.planning.ocp import MultiPhaseOCP, OCPShape
from agv_core.vehicle.params import VehicleParams

_SHAPES_REQUESTED: set[tuple[VehicleParams, OCPShape, Path]] = set()


def unrequested(vehicle: VehicleParams, shapes: list[OCPShape], folder: Path) -> list[OCPShape]:
    """The shapes no background process of this process compiles yet; marks them requested."""
    fresh = [s for s in shapes if (vehicle, s, folder) not in _SHAPES_REQUESTED]
    _SHAPES_REQUESTED.update((vehicle, s, folder) for s in fresh)
    return fresh


def _compile_shapes(
    vehicle: VehicleParams,
    shapes: list[OCPShape],
    names: list[str],
    folder: Path,
    compiler: str,
    flags: tuple[str, ...],
) -> None:
    detach()
    libraries = Libraries(folder, compiler, flags)
    for shape, name in zip(shapes, names, strict=True):
        nlp = MultiPhaseOCP(shape, vehicle).nlp
        path = libraries.path_of(name, nlp)
        if libraries.ready(path):
            continue
        generator = ca.nlpsol("generate", "ipopt", nlp, {"expand": True})
        libraries.compile_now([(path, nlp_functions(generator))], workers=1)


def compile_in_background(
    libraries: Libraries, vehicle: VehicleParams, shapes: list[OCPShape], names: list[str]
) -> BaseProcess:
    """Start the compiling process (a daemon: it ends with this process); returns it."""
    process = mp.get_context("spawn").Process(
        target=_compile_shapes,
        args=(vehicle, shapes, names, libraries.folder, libraries.compiler, libraries.flags),
        name="agv-codegen",
        daemon=True,
    )
    process.start()
    return process
