"""The plant's compiled step function computes what the interpreted one does, bit for bit.

The full plant, driven for 3 s; its speed is measured by
bench/vehicle_validation.py --codegen on (docs/performance.md).
"""

import logging

import numpy as np
import pytest

from agv_core.codegen import Libraries, find_compiler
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
