"""The processor stands on its own: importing it loads neither the vehicle nor the planner."""

import subprocess
import sys


def test_importing_the_regions_loads_neither_vehicle_nor_planning() -> None:
    code = (
        "import sys, agv_core.regions, agv_core.regions.processor\n"
        "print(sorted(m for m in sys.modules\n"
        "      if m.startswith(('agv_core.vehicle', 'agv_core.planning'))))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"
