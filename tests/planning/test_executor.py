"""The executors: a failed solve is a result, a bug raises (in the parent, for a worker's)."""

import numpy as np
import pytest

from agv_core.planning import Goal, OCPShape, Planner, PlanningState, ProcessExecutor
from agv_core.planning.budget import step_budget
from agv_core.planning.candidates import solver_key
from agv_core.planning.executor import SolveJob, WorkerError, run_job
from agv_core.vehicle.params import VehicleParams
from tests.planning.conftest import NORTH, TEST_SETTINGS, corridor_north

KEY = solver_key(TEST_SETTINGS, OCPShape(1, 2, 4, 8), warm=False, symbolic="SX")


def test_a_solve_casadi_refuses_is_a_failed_result(cache):
    # The OCP has 89 variables: CasADi refuses a 3-element initial guess (a RuntimeError).
    result = run_job(cache, SolveJob(KEY, {"x0": np.zeros(3)}))
    assert result.status.startswith("Error: ") and result.x is None
    assert result.iterations == 0


def test_a_bug_in_a_solve_job_raises(cache):
    with pytest.raises(TypeError):
        run_job(cache, SolveJob(KEY, None))  # type: ignore[arg-type]


def test_a_bug_in_a_worker_raises_in_the_parent_and_the_worker_stays_up():
    executor = ProcessExecutor(VehicleParams(), workers=1)
    try:
        with pytest.raises(WorkerError, match="TypeError"):
            executor.run([SolveJob(KEY, None)], step_budget("work", 10.0))  # type: ignore[arg-type]
        plan = Planner(TEST_SETTINGS, executor=executor).plan(
            PlanningState.first(0.0, 0.0, NORTH, 20.0),
            [[corridor_north()]],
            Goal(0.0, 300.0, approach_deg=90.0),
        )
    finally:
        executor.close()
    assert plan.best is not None and plan.best.success
