"""Compiling the plant's step function in a separate, low-priority process.

With ``codegen = "background"`` (the web app) a ``Plant`` loads a compiled step already in the
cache and never compiles one itself; this process compiles it for the next ``Plant`` of the same
parameters, on one core at the lowest CPU priority (``agv_core.codegen.detach``). The library
appears under its final name only when complete (``Libraries._compile``).
"""

from __future__ import annotations

import multiprocessing as mp
from multiprocessing.process import BaseProcess
from pathlib import Path

from agv_core.codegen import Libraries, detach
from agv_core.plant.model import folded_step_function
from agv_core.plant.params import PlantParams

_PLANTS_REQUESTED: set[PlantParams] = set()


def _compile_plant(
    params: PlantParams, folder: Path, compiler: str, flags: tuple[str, ...]
) -> None:
    detach()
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
