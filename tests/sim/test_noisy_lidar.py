"""The closed loop with a noisy LIDAR: the shipped noisy scenario in both modes, reproducibly."""

from dataclasses import replace

import numpy as np
import pytest

from agv_core.sensing.lidar import scan
from agv_core.sim.closed_loop import Simulation
from agv_core.sim.scenario import load
from app.catalogue import SCENARIOS

NOISY = SCENARIOS / "noisy_lidar.toml"


@pytest.mark.parametrize("mode", ["variable", "constant"])
def test_both_modes_clear_the_field_through_the_noise(mode):
    scenario = load(NOISY)
    assert scenario.lidar.noise_std > 0 and scenario.lidar.dropout > 0
    summary = Simulation(scenario, mode=mode).run()
    assert summary["outcome"] == "reached"
    assert summary["min_clearance_m"] > 0.0 and summary["min_rear_fz_n"] > 1000.0


def test_the_same_seed_gives_the_same_run():
    scenario = load(NOISY)
    runs = [Simulation(scenario), Simulation(scenario)]
    frames = [[sim.cycle() for _ in range(6)] for sim in runs]  # 3 s: the first obstacles in view
    last = frames[0][-1].scan
    perfect = replace(scenario.lidar, noise_std=0.0, dropout=0.0)
    exact = scan(last.pose, scenario.world().obstacles, perfect)
    assert exact.hit.any() and not np.array_equal(last.ranges, exact.ranges)  # the noisy one
    for a, b in zip(frames[0], frames[1], strict=True):
        assert np.array_equal(a.scan.ranges, b.scan.ranges)
        assert (a.plan.best.sequence, a.plan.best.cost) == (b.plan.best.sequence, b.plan.best.cost)
    assert runs[0].trace.rows == runs[1].trace.rows
