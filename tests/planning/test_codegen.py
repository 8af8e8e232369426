"""Compiled NLP functions: the same plan as the interpreted ones, cached, optional.

One small shape (one phase, 1 x 3 LGR points, 4 lines) keeps the compiles to seconds.
"""

import logging
from dataclasses import replace

import numpy as np
import pytest

from agv_core.codegen import Libraries, find_compiler
from agv_core.planning import Goal, Planner, PlanningState, SolverCache
from agv_core.vehicle.params import VehicleParams
from tests.planning.conftest import NORTH, TEST_SETTINGS, corridor_north

SMALL = replace(
    TEST_SETTINGS, intervals=1, degree=3, coarse_intervals=1, coarse_degree=3, max_lines=4
)
needs_compiler = pytest.mark.skipif(find_compiler() is None, reason="no C compiler")


def plan_once(cache: SolverCache, codegen: str):
    planner = Planner(replace(SMALL, codegen=codegen), cache=cache)
    return planner.plan(
        PlanningState.first(0.0, 0.0, NORTH, 15.0),
        [[corridor_north()]],
        Goal(0.0, 300.0, approach_deg=90.0),
    ).candidates[0]


def assert_same_solve(a, b):
    assert a.status == b.status and a.iterations == b.iterations
    np.testing.assert_array_equal(a.solution.nodes.X, b.solution.nodes.X)
    np.testing.assert_array_equal(a.solution.nodes.Z, b.solution.nodes.Z)
    assert a.cost == b.cost


@pytest.fixture(scope="module")
def interpreted():
    return plan_once(SolverCache(VehicleParams()), "off")


@needs_compiler
def test_compiled_functions_give_the_interpreted_plan_bit_for_bit(tmp_path, interpreted):
    cache = SolverCache(VehicleParams(), Libraries(tmp_path))
    compiled = plan_once(cache, "on")
    assert interpreted.success
    assert cache.loaded, "the solve did not use a compiled library"
    assert len(list(tmp_path.glob("*.so"))) == 1
    assert not list(tmp_path.glob("*.c")), "the C source is left behind"
    assert_same_solve(interpreted, compiled)
    # A second process (a fresh cache) finds the library instead of compiling it again.
    (library,) = tmp_path.glob("*.so")
    made = library.stat().st_mtime_ns
    again = SolverCache(VehicleParams(), Libraries(tmp_path))
    assert_same_solve(interpreted, plan_once(again, "on"))
    assert again.loaded and library.stat().st_mtime_ns == made


@needs_compiler
def test_background_compile_serves_interpreted_first_then_compiled(tmp_path, interpreted):
    cache = SolverCache(VehicleParams(), Libraries(tmp_path))
    first = plan_once(cache, "background")
    assert cache.compiling
    cache.wait()
    assert cache.compiling[0].exitcode == 0
    assert not cache.loaded and cache.interim
    second = plan_once(cache, "background")
    assert cache.loaded and not cache.interim
    assert_same_solve(interpreted, first)
    assert_same_solve(interpreted, second)


def test_without_a_compiler_everything_is_interpreted_and_one_line_says_so(
    tmp_path, interpreted, caplog
):
    cache = SolverCache(VehicleParams(), Libraries(tmp_path, compiler=None, find=False))
    with caplog.at_level(logging.WARNING, logger="agv_core.codegen"):
        planner = Planner(replace(SMALL, codegen="on"), cache=cache)
        planner.warm_up([1])
        got = plan_once(cache, "on")
        plan_once(cache, "background")
    assert not cache.loaded and not list(tmp_path.glob("*.so"))
    assert len(caplog.records) == 1 and "no C compiler" in caplog.records[0].getMessage()
    assert_same_solve(interpreted, got)


def test_an_unknown_codegen_mode_is_refused():
    with pytest.raises(ValueError, match="codegen"):
        replace(SMALL, codegen="fast")
