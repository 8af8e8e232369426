"""The truck as drawn: four wheel nodes that steer by delta and spin by omega."""

import math

import numpy as np
import pytest
import viser.transforms as vtf

from tests.app.test_timeline import steps


def yaw_and_spin(frame) -> tuple[float, float]:
    matrix = vtf.SO3(np.asarray(frame.wxyz)).as_matrix()
    axle = matrix[:, 1]  # where the wheel's axle points, in the truck's frame
    return math.atan2(-axle[0], axle[1]), math.atan2(matrix[0, 2], matrix[2, 2])


def test_front_wheels_steer_and_every_wheel_spins(app):
    steps(app, 2)
    app.runner.play()
    truck = app.scene.truck
    before = dict(truck.spin)
    state = app.runner.view().state
    assert state.u > 10.0
    from app.server import UPDATE_HZ

    deadline = 40
    while deadline and any(truck.spin[w] == before[w] for w in truck.spin):
        app._stop.wait(1.0 / UPDATE_HZ)
        deadline -= 1
    assert all(truck.spin[w] != before[w] for w in truck.spin)
    app.runner.pause()
    app.draw()
    state = app.runner.view().state
    for name, frame in truck.frames.items():
        yaw, _spin = yaw_and_spin(frame)
        expected = float(state.delta) if name in ("wheel_fl", "wheel_fr") else 0.0
        assert yaw == pytest.approx(expected, abs=1e-6), name
