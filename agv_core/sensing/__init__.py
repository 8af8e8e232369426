"""sensing stage of the pipeline (paper Fig. 1): obstacle polygons and the planar LIDAR."""

from agv_core.sensing.lidar import Lidar, LidarParams, ObstacleSet, Scan, scan, validate_pose
from agv_core.sensing.obstacles import box, circle, obstacle_edges, polygon, validate_obstacles

__all__ = [
    "Lidar",
    "LidarParams",
    "ObstacleSet",
    "Scan",
    "box",
    "circle",
    "obstacle_edges",
    "polygon",
    "scan",
    "validate_obstacles",
    "validate_pose",
]
