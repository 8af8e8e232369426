"""The work budget: caps counted in IPOPT iterations, a step that stops admitting solves when its
work is spent, and the same candidates with one worker or two."""

from dataclasses import replace

import pytest

from agv_core.planning import (
    Goal,
    OCPShape,
    Planner,
    PlannerSettings,
    PlanningState,
    ProcessExecutor,
    SolverCache,
    SolverKey,
)
from agv_core.planning.budget import iterations_within, solve_work
from agv_core.planning.executor import SKIPPED
from agv_core.vehicle.params import VehicleParams
from tests.planning.conftest import NORTH, corridor_north, l_shape

GOAL = Goal(0.0, 300.0, approach_deg=90.0)
SHAPE = OCPShape(2, 2, 4, 8)


def test_a_cap_in_work_seconds_is_the_most_iterations_that_fit_it():
    for cap in (0.01, 0.1, 0.2, 0.45):
        most = iterations_within(SHAPE.n_variables, cap)
        assert solve_work(SHAPE.n_variables, most) <= cap < solve_work(SHAPE.n_variables, most + 1)
    work = SolverKey(SHAPE, False, (("max_iter", 300),), 0.2, "work").ipopt_options()
    assert work["max_iter"] == iterations_within(SHAPE.n_variables, 0.2) < 300
    assert "max_wall_time" not in work
    wall = SolverKey(SHAPE, False, (("max_iter", 300),), 0.2, "wall").ipopt_options()
    assert wall["max_wall_time"] == 0.2 and wall["max_iter"] == 300
    # A generous cap leaves IPOPT's own iteration limit in place.
    assert SolverKey(SHAPE, False, (("max_iter", 300),), 30.0).ipopt_options()["max_iter"] == 300


def test_a_capped_solve_stops_at_the_iterations_its_cap_allows(cache):
    # Braking into an L-shaped turn from 12 m/s takes IPOPT dozens of iterations from cold.
    settings = replace(PlannerSettings(), solve_time_cap=0.02, step_time_cap=1.0)
    plan = Planner(settings, cache=cache).plan(
        PlanningState.first(0.0, 0.0, NORTH, 12.0),
        [list(l_shape())],
        Goal(150.0, 30.0, approach_deg=0.0),
    )
    (candidate,) = plan.candidates
    n = candidate.solution.shape.n_variables
    assert candidate.status == "Maximum_Iterations_Exceeded"
    assert candidate.iterations == iterations_within(n, 0.02)
    assert candidate.work_s == pytest.approx(solve_work(n, candidate.iterations))


def three_corridors(planner: Planner):
    state = PlanningState.first(0.0, 0.0, NORTH, 20.0)
    return planner.plan(state, [[corridor_north()]] * 3, GOAL)


@pytest.fixture(scope="module")
def one_solve_work(cache) -> float:
    """The work of one cold corridor solve (all three are the same NLP)."""
    plan = three_corridors(Planner(PlannerSettings(), cache=cache))
    works = {c.work_s for c in plan.candidates}
    assert len(works) == 1 and all(c.success for c in plan.candidates)
    return works.pop()


def tight(work: float) -> PlannerSettings:
    """A step budget that admits two of three solves of ``work`` each (cold cap 0.2 s): the
    first leaves 0.2 + 0.5 work, the second 0.2 - 0.5 work, less than a cap."""
    return replace(PlannerSettings(), solve_time_cap=0.2, step_time_cap=0.2 + 1.5 * work)


def test_a_step_admits_a_solve_only_while_its_cap_fits_the_work_left(cache, one_solve_work):
    plan = three_corridors(Planner(tight(one_solve_work), cache=cache))
    assert [c.status == SKIPPED for c in plan.candidates] == [False, False, True]
    assert plan.step_work_s == pytest.approx(2 * one_solve_work)


def test_two_workers_keep_exactly_the_candidates_one_keeps(cache, one_solve_work):
    settings = tight(one_solve_work)
    serial = three_corridors(Planner(settings, cache=cache))
    executor = ProcessExecutor(VehicleParams(), workers=2)
    try:
        parallel = three_corridors(Planner(settings, executor=executor))
    finally:
        executor.close()
    # Worker 0 solved the third corridor too (its own share fitted); the step keeps what a
    # serial run keeps.
    for a, b in zip(serial.candidates, parallel.candidates, strict=True):
        assert (a.status, a.iterations, a.cost, a.work_s) == (
            b.status,
            b.iterations,
            b.cost,
            b.work_s,
        )
    assert serial.trajectory.x.tobytes() == parallel.trajectory.x.tobytes()


def test_an_ipopt_opt_file_in_the_working_directory_changes_nothing(tmp_path, monkeypatch):
    (tmp_path / "ipopt.opt").write_text("max_cpu_time 1e-6\n")  # would stop every solve at once
    monkeypatch.chdir(tmp_path)
    plan = three_corridors(Planner(PlannerSettings(), cache=SolverCache(VehicleParams())))
    assert all(c.success and c.iterations > 1 for c in plan.candidates)
