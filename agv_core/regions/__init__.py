"""regions stage of the pipeline (paper Fig. 1): scan -> safe region of convex sub-regions.

``process(scan, settings, goal, speed)`` simplifies the scanned obstacle boundary into lines,
applies the safety margin, partitions the safe area into triangles and openings (paper
section 2, Fig. 3), marks the openings the truck cannot steer into and ranks the sub-region
sequences towards the goal.
"""

from agv_core.regions.processor import process
from agv_core.regions.settings import RegionSettings
from agv_core.regions.types import RegionSequence, SafeRegion, SubRegion

__all__ = ["RegionSequence", "RegionSettings", "SafeRegion", "SubRegion", "process"]
