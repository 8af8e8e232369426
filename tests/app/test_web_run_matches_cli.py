"""The web planner, played to the end through its own panel, gives the run ``agv simulate`` gives.

A scenario with other weights is uploaded first, so that picking the case's scenario moves
the sliders; the mode is picked in the Mode dropdown, as a user would.
The run is paced by the wall clock (here at 4x); the planner's work budget makes what it plans
independent of that pacing and of the display thread's load.
"""

import pytest

from agv_core.sim.closed_loop import Simulation
from agv_core.sim.scenario import load
from app.catalogue import DEFAULT_SCENARIO, SCENARIOS
from app.server import PlannerApp
from tests.app.test_app_inprocess import wait_for

OTHER = (
    (SCENARIOS / "paper_s1.toml")
    .read_text()
    .replace('name = "paper_s1"', 'name = "other"')
    .replace("U_threshold = 21.0", "U_threshold = 12.0\nw_t = 0.2\nw_psi = 0.1\nw_I3 = 3.0")
)
CASES = [(name, mode) for name in ("paper_s1", "paper_s2") for mode in ("variable", "constant")]


@pytest.fixture(scope="module")
def app():
    planner = PlannerApp(load(DEFAULT_SCENARIO), port=0)
    planner.start()
    yield planner
    planner.stop()


@pytest.mark.parametrize(("name", "mode"), CASES)
def test_playing_to_the_end_gives_the_outcome_and_time_of_agv_simulate(app, name, mode):
    expected = Simulation(load(SCENARIOS / f"{name}.toml"), mode).run()
    assert app.upload("other.toml", OTHER.encode(), lambda *note: None)
    wait_for(lambda: app.runner.scenario.name == "other", what="the upload")
    wait_for(lambda: app.runner.settings.weights.w_t == 0.2, what="its weights")
    app.choose(name)  # what picking it in the Scenario dropdown calls
    wait_for(lambda: app.runner.scenario.name == name, what=f"{name} to load")
    app.panel.mode.value = mode
    wait_for(lambda: app.runner.sim.mode == mode and app.runner.view().t == 0.0, what="the mode")
    app.panel.speed.value = 4.0
    app.panel.pause_on_events.value = False  # a fallback would pause the run
    app.runner.play()
    wait_for(lambda: app.runner.view().outcome != "running", 240, "the run to end")
    sim = app.runner.sim
    assert (sim.outcome, sim.time_to_goal) == (expected["outcome"], expected["time_to_goal_s"])
    assert len(sim.trace.replans) == expected["replans"]
    assert sum(r.is_fallback for r in sim.trace.replans) == expected["fallbacks"]
    app.runner.pause()
    app.runner.reset()
