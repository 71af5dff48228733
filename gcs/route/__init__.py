"""Terrain routes (the paper's first two layers), offline in the ground station.

`plan_route` puts straight-leg waypoints over a `sim.terrain.Terrain` with clearance and a
ceiling; `smooth_route` turns them into a feasible, timed `Trajectory` by RBF
interpolation; `clearance` measures any track against the terrain; `gcs.route.mission`
turns a trajectory into terrain-frame mission items the plane's AUTO flies.
"""

from gcs.route.planner import Route, plan_route
from gcs.route.smoother import Trajectory, TrajectorySample, clearance, smooth_route
from gcs.route.spec import RouteSpec

__all__ = ["RouteSpec", "Route", "plan_route", "Trajectory", "TrajectorySample", "smooth_route",
           "clearance"]
