"""bjadwa planners: grid maps, global search (A*, BA*, Floyd-A*, BJA*, Theta*), path
post-processing, the kinematic bicycle model and the (improved) Dynamic Window Approach.

Pure numpy/numba: nothing here imports gymnasium or pymunk.
"""

from planners.api import METHODS, get_planner, plan
from planners.dwa import ClassicDWA, ClassicDWAConfig, ImprovedDWA, ImprovedDWAConfig
from planners.fusion import BJADWAPlanner, FusionConfig
from planners.geometry import count_turns, path_length, segment_is_free, supercover, validate_path
from planners.grid import GridMap
from planners.movingai import Scenario, load_scenarios, map_for_scenario, read_map
from planners.obstacles import MovingObstacles
from planners.result import PlanResult
from planners.smoothing import SmoothingResult, smooth_path
from planners.vehicle import VehicleParams

__all__ = [
    "BJADWAPlanner",
    "ClassicDWA",
    "ClassicDWAConfig",
    "FusionConfig",
    "ImprovedDWA",
    "ImprovedDWAConfig",
    "METHODS",
    "MovingObstacles",
    "GridMap",
    "PlanResult",
    "Scenario",
    "SmoothingResult",
    "VehicleParams",
    "count_turns",
    "get_planner",
    "load_scenarios",
    "map_for_scenario",
    "path_length",
    "plan",
    "read_map",
    "segment_is_free",
    "smooth_path",
    "supercover",
    "validate_path",
]
