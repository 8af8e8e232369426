"""The in-process web planner on the default scenario, started for one test and stopped after
(modules that share one server for all their tests define their own ``app``)."""

import pytest

from agv_core.sim.scenario import load
from app.catalogue import DEFAULT_SCENARIO
from app.server import PlannerApp


@pytest.fixture
def app():
    planner = PlannerApp(load(DEFAULT_SCENARIO), port=0)
    planner.start()
    yield planner
    planner.stop()
