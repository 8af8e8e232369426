"""The plant: the truck being driven (paper Fig. 1), a 14-DoF model that plays the real truck.

Sprung-mass x, y, z, roll, pitch and yaw, four unsprung vertical travels and four wheel spins,
with its combined-slip tires, powertrain, brake, steering actuator and the low-level driver
that turns a plan into pedal and steering inputs; the paper's manoeuvres (Figs. 7-12) and the
figures measured on them (docs/vehicle.md, "The 14-DoF plant").

The plant may import ``agv_core.vehicle`` (the truck's parameters, tires and acceleration
envelope), ``agv_core.codegen`` and ``agv_core.checks``, nothing else of ``agv_core``; the
planner never imports the plant (``tests/test_layering.py``).
"""
