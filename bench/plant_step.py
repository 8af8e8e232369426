"""Benchmark: the cost of one 20 ms control period of the 14-DoF plant, part by part.

    python bench/plant_step.py [--rounds 15] [--periods 200] [--json PATH]

The workload is the first ``--periods`` control periods of the sine steer that
``bench/vehicle_validation.py`` times for its speed figure (``time_per_sim_second``). Its states,
inputs and gear ratios are recorded once; the calls below replay them, so every part computes the
same periods (the arithmetic's cost depends on the state: about a third less for a truck at
rest). Each round runs every part once, round-robin (one sitting, alternating), so a change of
the machine's load touches all of them alike. Prints the median, p95 and max over the rounds of
the mean wall time per period [ms], and the median of this thread's CPU time per period (which
leaves out the time spent waiting for a core on a loaded machine):

- ``C arithmetic``: the compiled library's own entry point (``plant_step_folded``) called
  through ctypes on preallocated arg/res/iw/w arrays: the floor of any call from Python;
- ``C, math functions stubbed``: the same C with sin, cos, atan and tanh defined as a
  multiplication (other numbers; compiled into a temporary folder): what the rest costs;
- ``compiled, buffer``: the call ``Plant`` makes (``InPlaceCall``, CasADi's ``Function.buffer``);
- ``compiled, plain call``: ``step(x, u, n_total)`` and its three outputs as numpy arrays;
- ``interpreted, ...``: the same two calls of the unrolled SX step (``codegen = "off"``);
- ``bench period``: the sine steer itself (its policy, ``Driver.cruise``, ``Plant.step`` and the
  record), compiled and interpreted; divided by 20 ms it is the wall seconds per simulated
  second;
- ``Python per period``: compiled bench period minus C arithmetic, per round.

Needs a C compiler, or the plant's library in the cache, for the compiled parts.
"""

from __future__ import annotations

import argparse
import ctypes
import json
import os
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import casadi as ca
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from agv_core.codegen import Libraries
from agv_core.plant import experiments as ex
from agv_core.plant.model import N_STATE, OUT, folded_step_function
from agv_core.plant.plant import Plant, PlantInputs

MATH_STUBS = "".join(
    f"#define {name}(a) ((a) * {factor})\n"
    for name, factor in (("sin", 0.999), ("cos", 0.998), ("atan", 0.997), ("tanh", 0.996))
)
Periods = tuple[np.ndarray, np.ndarray, np.ndarray]  # x (k, N_STATE), u (k, 3), n_total (k, 1)


def record_periods(plant: Plant, periods: int) -> Periods:
    """The state, inputs and gear ratio at the start of each of the sine steer's first periods."""
    xs, us, ns = [], [], []
    step = plant.step

    def recording_step(inputs: PlantInputs):
        xs.append(plant._x.copy())
        us.append([inputs.steer, inputs.throttle, inputs.brake])
        ns.append([plant._n_total()])
        return step(inputs)

    plant.step = recording_step  # type: ignore[method-assign]
    try:
        ex.sine_steer(plant, duration=periods * plant.params.control_period)
    finally:
        del plant.step
    return np.array(xs), np.array(us), np.array(ns)


def _outputs(k: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    return np.zeros((k, N_STATE)), np.zeros((k, 4)), np.zeros((k, len(OUT)))


def c_entry_point(plant: Plant, periods: Periods, path: Path) -> tuple[Callable, tuple]:
    """The step's C function in the library at ``path``, one preallocated arg/res array per
    period: no copy."""
    library = ctypes.CDLL(str(path))
    name = plant._step.name()
    sizes = [ctypes.c_longlong() for _ in range(4)]  # casadi_int: long long
    getattr(library, f"{name}_work")(*(ctypes.byref(s) for s in sizes))
    n_arg, n_res, n_iw, n_w = (s.value for s in sizes)
    pointer = ctypes.POINTER(ctypes.c_double)
    outputs = _outputs(len(periods[0]))
    iw = (ctypes.c_longlong * max(n_iw, 1))()
    w = np.zeros(max(n_w, 1))
    calls = []
    for k in range(len(periods[0])):
        arg, res = (pointer * n_arg)(), (pointer * n_res)()
        for i, a in enumerate(periods):
            arg[i] = a[k].ctypes.data_as(pointer)
        for i, a in enumerate(outputs):
            res[i] = a[k].ctypes.data_as(pointer)
        calls.append((ctypes.addressof(arg), ctypes.addressof(res), arg, res))
    function = getattr(library, name)
    function.restype = ctypes.c_int
    function.argtypes = [ctypes.c_void_p] * 4 + [ctypes.c_int]
    iw_address, w_address = ctypes.addressof(iw), w.ctypes.data

    def run() -> None:
        for arg, res, _, _ in calls:
            function(arg, res, iw_address, w_address, 0)

    run.keep = (library, iw, w, calls, periods, outputs)  # type: ignore[attr-defined]
    return run, outputs


def stubbed_math_library(plant: Plant, folder: Path) -> Path:
    """The step's C with sin, cos, atan and tanh defined as multiplications, compiled with the
    cache's compiler and flags: wrong numbers, for the share of those functions in the
    arithmetic."""
    libraries = Libraries()
    if not libraries.available:
        raise SystemExit("no C compiler for the stubbed-math library")
    generator = ca.CodeGenerator("plant_stubbed_math", {"with_header": False})
    generator.add(folded_step_function(plant.params))
    source = Path(generator.generate(str(folder) + os.sep))
    include = "#include <math.h>\n"
    source.write_text(source.read_text().replace(include, include + MATH_STUBS, 1))
    library = folder / "plant_stubbed_math.so"
    command = [str(libraries.compiler), *libraries.flags, str(source), "-o", str(library), "-lm"]
    subprocess.run(command, check=True, capture_output=True)
    return library


def plain_call(step: ca.Function, periods: Periods) -> tuple[Callable, tuple]:
    """``step(x, u, n_total)`` with u a list and n_total a float, as ``Plant`` called it."""
    xs, us, ns = periods[0], periods[1].tolist(), periods[2][:, 0].tolist()
    outputs = _outputs(len(xs))

    def run() -> None:
        for k, (x, u, n) in enumerate(zip(xs, us, ns, strict=True)):
            for out, value in zip(outputs, step(x, u, n), strict=True):
                out[k] = np.asarray(value).ravel()

    return run, outputs


def buffer_call(step: ca.Function, periods: Periods) -> tuple[Callable, tuple]:
    """CasADi's ``Function.buffer`` on bound arrays, each period's inputs copied into them."""
    bound_in = (np.zeros(N_STATE), np.zeros(3), np.zeros(1))
    bound_out = (np.zeros(N_STATE), np.zeros(4), np.zeros(len(OUT)))
    buffer, evaluate = step.buffer()
    for i, a in enumerate(bound_in):
        buffer.set_arg(i, memoryview(a))
    for i, a in enumerate(bound_out):
        buffer.set_res(i, memoryview(a))
    outputs = _outputs(len(periods[0]))

    def run() -> None:
        for k in range(len(periods[0])):
            for bound, a in zip(bound_in, periods, strict=True):
                bound[:] = a[k]
            evaluate()
            for out, bound in zip(outputs, bound_out, strict=True):
                out[k] = bound

    run.keep = (buffer, bound_in, bound_out)  # type: ignore[attr-defined]
    return run, outputs


def bench_period(plant: Plant, periods: int) -> Callable:
    def run() -> None:
        ex.sine_steer(plant, duration=periods * plant.params.control_period)

    return run


def parts(periods: int, folder: Path) -> dict[str, tuple[Callable, int]]:
    """Every part, with the number of periods one run of it computes."""
    compiled = Plant(codegen="on")
    if not compiled.compiled:
        raise SystemExit("no compiled plant step (no C compiler and none in the cache)")
    interpreted = Plant(codegen="off")
    replay = record_periods(compiled, periods)
    k = len(replay[0])
    runs = {
        "C arithmetic (ctypes)": c_entry_point(
            compiled, replay, Libraries().path_of_function(folded_step_function(compiled.params))
        ),
        "compiled, buffer": buffer_call(compiled._step, replay),
        "compiled, plain call": plain_call(compiled._step, replay),
        "interpreted, buffer": buffer_call(interpreted._step, replay),
        "interpreted, plain call": plain_call(interpreted._step, replay),
    }
    reference = None
    for name, (run, outputs) in runs.items():
        run()
        reference = reference or outputs
        if not all(np.array_equal(a, b) for a, b in zip(outputs, reference, strict=True)):
            raise SystemExit(f"{name} computed other numbers than the C arithmetic")
    table = {name: (run, k) for name, (run, _) in runs.items()}
    stubbed, _ = c_entry_point(compiled, replay, stubbed_math_library(compiled, folder))
    table["C, math functions stubbed"] = (stubbed, k)
    table["bench period, compiled"] = (bench_period(compiled, periods), periods)
    table["bench period, interpreted"] = (bench_period(interpreted, periods), periods)
    return table


def measure(rounds: int, periods: int) -> dict[str, dict[str, float]]:
    """Per part: median, p95 and max over the rounds of the mean ms per period."""
    wall: dict[str, list[float]] = {}
    cpu: dict[str, list[float]] = {}
    with tempfile.TemporaryDirectory() as folder:  # the stubbed library, loaded until the end
        table = parts(periods, Path(folder))
        for name in table:
            wall[name], cpu[name] = [], []
        for _ in range(rounds):
            for name, (run, k) in table.items():
                start, start_cpu = time.perf_counter(), time.thread_time()
                run()
                wall[name].append((time.perf_counter() - start) / k * 1e3)
                cpu[name].append((time.thread_time() - start_cpu) / k * 1e3)
    for samples in (wall, cpu):
        samples["Python per period"] = list(
            np.subtract(samples["bench period, compiled"], samples["C arithmetic (ctypes)"])
        )
    return {
        name: {
            "median_ms": float(np.median(s)),
            "p95_ms": float(np.percentile(s, 95)),
            "max_ms": float(np.max(s)),
            "cpu_median_ms": float(np.median(cpu[name])),
        }
        for name, s in wall.items()
    }


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=15)
    parser.add_argument("--periods", type=int, default=200)
    parser.add_argument("--json", type=Path, default=None)
    args = parser.parse_args(argv)
    result = measure(args.rounds, args.periods)
    print(f"{'part (ms per 20 ms period)':<28}{'median':>9}{'p95':>9}{'max':>9}{'CPU':>9}")
    for name, row in result.items():
        times = (row[key] for key in ("median_ms", "p95_ms", "max_ms", "cpu_median_ms"))
        print(f"{name:<28}" + "".join(f"{value:9.4f}" for value in times))
    for name in ("C arithmetic (ctypes)", "bench period, compiled"):
        row = result[name]
        print(
            f"{name}: {row['median_ms'] / 20.0:.4f} wall s, {row['cpu_median_ms'] / 20.0:.4f} "
            "CPU s per simulated s (medians / 20 ms)"
        )
    if args.json:
        args.json.write_text(json.dumps(result, indent=2) + "\n")


if __name__ == "__main__":
    main()
