"""Compiling libraries in a separate, low-priority process (``codegen = "background"``).

The process builds the OCPs of the given shapes (or the plant's step function) itself,
generates their C source and compiles it into the cache folder, one after the other on one
core, at the lowest CPU priority: the planner's process keeps its core and never shares a
CasADi object with another thread. A library appears under its final name only when complete
(``Libraries._compile``).
"""

from __future__ import annotations

import contextlib
import ctypes
import multiprocessing as mp
import os
import signal
from multiprocessing.process import BaseProcess
from pathlib import Path

import casadi as ca

from agv_core.codegen import Libraries, nlp_functions
from agv_core.planning.ocp import MultiPhaseOCP, OCPShape
from agv_core.vehicle.params import VehicleParams
from agv_core.vehicle.plant_model import folded_step_function
from agv_core.vehicle.plant_params import PlantParams

_PLANTS_REQUESTED: set[PlantParams] = set()
_SHAPES_REQUESTED: set[tuple[VehicleParams, OCPShape, Path]] = set()
PR_SET_PDEATHSIG = 1  # prctl(2): the signal this process gets when its parent dies


def _detach() -> None:
    """Run at the lowest priority, hold none of the parent's terminal or pipes (a caller that
    reads the parent's output to its end must not wait for a compile), and die with the parent
    (Linux; elsewhere the process ends when its compile does)."""
    with contextlib.suppress(OSError):
        os.nice(19)
    devnull = os.open(os.devnull, os.O_RDWR)
    for fd in (0, 1, 2):
        os.dup2(devnull, fd)
    os.close(devnull)
    with contextlib.suppress(OSError, AttributeError):
        ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, int(signal.SIGKILL))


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
    _detach()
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


def _compile_plant(
    params: PlantParams, folder: Path, compiler: str, flags: tuple[str, ...]
) -> None:
    _detach()
    libraries = Libraries(folder, compiler, flags)
    step = folded_step_function(params)
    libraries.compile_now([(libraries.path_of_function(step), [step])], workers=1)


def compile_plant_in_background(libraries: Libraries, params: PlantParams) -> BaseProcess | None:
    """Start a process compiling the plant's step (once per process and parameters); the next
    ``Plant(params, codegen="background")`` loads it. None if nothing was started."""
    if params in _PLANTS_REQUESTED or not libraries.available or mp.current_process().daemon:
        return None
    _PLANTS_REQUESTED.add(params)
    process = mp.get_context("spawn").Process(
        target=_compile_plant,
        args=(params, libraries.folder, libraries.compiler, libraries.flags),
        name="agv-codegen-plant",
        daemon=True,
    )
    process.start()
    return process
