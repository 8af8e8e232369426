"""The processor's settings for the default truck, the one the simulation drives."""

from agv_core.sim.truck import vehicle_region_settings
from agv_core.vehicle.params import VehicleParams

SETTINGS = vehicle_region_settings(VehicleParams())
