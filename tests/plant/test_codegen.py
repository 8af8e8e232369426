"""The plant's compiled step function computes what the interpreted one does, bit for bit, and
the in-place call ``Plant.step`` makes computes what the plain CasADi call does.

The full plant, driven for 3 s; its speed is measured by
bench/vehicle_validation.py --codegen on (docs/performance.md).
"""

import logging
import math

import numpy as np
import pytest

from agv_core.codegen import Libraries, find_compiler
from agv_core.plant.model import IDX, OUT
from agv_core.plant.params import PlantParams
from agv_core.plant.plant import Plant, PlantInputs

SHORT = PlantParams()  # the full plant: its folded step compiles in seconds


def drive(plant: Plant) -> np.ndarray:
    plant.reset(0.0, 0.0, 0.3, 12.0)
    states = []
    for k in range(150):  # 3 s: throttle, then a steer while braking
        steer = 0.05 * np.sin(k / 10.0) if k > 50 else 0.0
        inputs = PlantInputs(steer, 0.6 if k < 80 else 0.0, 0.0 if k < 80 else 0.3)
        states.append(plant.step(inputs).x.copy())
    return np.array(states)


@pytest.mark.skipif(find_compiler() is None, reason="no C compiler")
def test_compiled_plant_steps_are_the_interpreted_ones(tmp_path):
    compiled = Plant(SHORT, codegen="on", libraries=Libraries(tmp_path))
    assert compiled.compiled and len(list(tmp_path.glob("*.so"))) == 1
    interpreted = drive(Plant(SHORT))
    assert interpreted[-1, 3] > 1.0  # it moved
    np.testing.assert_array_equal(drive(compiled), interpreted)
    # "background" loads the library that is there and compiles nothing.
    again = Plant(SHORT, codegen="background", libraries=Libraries(tmp_path))
    assert again.compiled


def test_background_never_compiles_and_no_compiler_interprets(tmp_path, caplog):
    assert not Plant(SHORT, codegen="background", libraries=Libraries(tmp_path)).compiled
    assert not list(tmp_path.glob("*"))
    with caplog.at_level(logging.WARNING, logger="agv_core.codegen"):
        plant = Plant(SHORT, codegen="on", libraries=Libraries(tmp_path, None, find=False))
    assert not plant.compiled
    assert [r.getMessage() for r in caplog.records if "no C compiler" in r.getMessage()]


def step_and_plain_call(plant: Plant, inputs: PlantInputs) -> tuple[list, list]:
    """One step through ``Plant.step`` (the in-place call) and through the plain CasADi call
    ``step(x, u, n_total)`` from the same state and gear: (x, F_z_min, outputs) of each."""
    u = [inputs.steer, inputs.throttle, inputs.brake]
    plain = [np.asarray(a).ravel() for a in plant._step(plant.state.x, u, plant._n_total())]
    s = plant.step(inputs)
    outputs = {OUT["a_x"]: s.a_x, OUT["a_y"]: s.a_y, OUT["engine_torque"]: s.engine_torque}
    outputs.update(enumerate(s.F_z))
    return [s.x, np.array(s.F_z_min), np.array(list(outputs.values()))], [
        plain[0],
        plain[1],
        plain[2][list(outputs)],
    ]


@pytest.mark.parametrize("codegen", ["off", "on"])
def test_in_place_step_gives_the_plain_calls_numbers_bit_for_bit(codegen, tmp_path):
    if codegen == "on" and find_compiler() is None:
        pytest.skip("no C compiler")
    plant = Plant(SHORT, codegen=codegen, libraries=Libraries(tmp_path))
    assert plant.compiled == (codegen == "on")
    plant.reset(0.0, 0.0, 0.3, 9.0)
    gears = set()
    for k in range(200):  # 4 s: throttle through the upshift at 10.2 m/s, then steer and brake
        steer = 0.05 * np.sin(k / 10.0) if k > 50 else 0.0
        inputs = PlantInputs(steer, 1.0 if k < 80 else 0.0, 0.0 if k < 80 else 0.6)
        stepped, plain = step_and_plain_call(plant, inputs)
        for a, b in zip(stepped, plain, strict=True):
            np.testing.assert_array_equal(a, b)
        gears.add(plant.state.gear)
    assert gears == {0, 1}  # both gear ratios n_total were fed to the call


def test_a_state_that_is_no_longer_finite_stops_the_plant():
    plant = Plant(SHORT)
    plant.reset(0.0, 0.0, 0.0, 5.0)
    plant._x[IDX["r"]] = math.nan  # the plant's own state, as a diverged step would leave it
    with pytest.raises(FloatingPointError, match=r"no longer finite at t = 0\.000 s"):
        plant.step(PlantInputs())
