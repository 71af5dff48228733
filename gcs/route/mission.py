"""A smoothed terrain trajectory as a mission the plane's AUTO flies (terrain-frame items).

The trajectory is sampled into ``MAV_CMD_NAV_WAYPOINT`` items in
``MAV_FRAME_GLOBAL_TERRAIN_ALT`` (10: altitude above the terrain at the item, as
ArduPilot flies them with its terrain database) at most ``spacing_m`` apart and at every
goal, so the straight lines the autopilot flies between them stay close to the smoothed
profile; a ``DO_CHANGE_SPEED`` to the route's speed comes first and a terrain-frame
``NAV_LOITER_UNLIM`` over the goal last, high enough for the whole circle's terrain,
so the plane never leaves the terrain route for a return at a fixed height.

Positions go from the terrain's local NED (origin = home) to latitude/longitude with
`sim.geodesy.ned_to_lla` (curvilinear, the simulator's GPS mapping).
"""

import math

import numpy as np

from gcs.errors import RouteError
from gcs.files.plan import Plan
from gcs.link.codec import mavlink
from gcs.mission_item import MissionItem, renumber
from gcs.route.smoother import Trajectory

__all__ = ["mission_items", "route_plan", "DEFAULT_SPACING", "DEFAULT_LOITER_RADIUS"]

DEFAULT_SPACING = 150.0        # m between waypoints along the track
DEFAULT_LOITER_RADIUS = 80.0   # m, the plane's WP_LOITER_RAD default
TERRAIN_FRAME = mavlink.MAV_FRAME_GLOBAL_TERRAIN_ALT


def _home_point(home):
    from sim.geodesy import GeodeticPoint

    try:
        lat, lon, alt = (float(v) for v in home)
    except (TypeError, ValueError):
        raise RouteError(f"home must be (lat_deg, lon_deg, alt_amsl), got {home!r}", "home") from None
    finite = all(math.isfinite(v) for v in (lat, lon, alt))
    if not (finite and -89.0 <= lat <= 89.0 and -180.0 <= lon <= 180.0):
        raise RouteError(f"home must be a finite (lat_deg, lon_deg, alt_amsl) on the globe, got {home!r}",
                         "home")
    return GeodeticPoint(lat=math.radians(lat), lon=math.radians(lon), alt=alt)


def _sample_distances(trajectory: Trajectory, spacing: float) -> np.ndarray:
    route = trajectory.route
    goals = route.distance[list(route.goals)]
    out = [goals[0]]
    for a, b in zip(goals[:-1], goals[1:]):
        count = max(1, int(math.ceil((b - a) / spacing - 1e-9)))
        out.extend(np.linspace(a, b, count + 1)[1:])
    return np.array(out)


def mission_items(trajectory: Trajectory, terrain, home, spacing_m: float = DEFAULT_SPACING,
                  loiter_radius_m: float = DEFAULT_LOITER_RADIUS):
    """Mission items (without home) flying ``trajectory`` over ``terrain``.

    Parameters
    ----------
    trajectory : Trajectory
    terrain : sim.terrain.Terrain
        The terrain the trajectory was planned over (its NED origin is ``home``).
    home : (lat_deg, lon_deg, alt_amsl)
        Where the terrain's origin is; terrain heights are metres above its altitude.
    spacing_m : float
        Longest distance between waypoints (m).
    loiter_radius_m : float
        Radius of the final loiter (m, > 0; negative is not accepted here).

    Returns
    -------
    list of gcs.mission_item.MissionItem
        ``DO_CHANGE_SPEED``, the waypoints (frame 10, ``z`` above terrain), the loiter.
    """
    if not isinstance(trajectory, Trajectory):
        raise RouteError(f"must be a Trajectory, got {type(trajectory).__name__}", "trajectory")
    for name, value in (("spacing_m", spacing_m), ("loiter_radius_m", loiter_radius_m)):
        if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0.0):
            raise RouteError(f"must be a positive number, got {value!r}", name)
    from sim.geodesy import ned_to_lla

    point = _home_point(home)
    spec = trajectory.route.spec
    s = _sample_distances(trajectory, spacing_m)
    north, east = trajectory.route.position(s)
    altitude = trajectory.altitude_at(s)
    agl = altitude - terrain.height(north, east)
    lat, lon, _ = ned_to_lla(north, east, np.zeros_like(north), point)
    items = [MissionItem(frame=mavlink.MAV_FRAME_MISSION, command=mavlink.MAV_CMD_DO_CHANGE_SPEED,
                         param1=0.0, param2=float(spec.speed_m_s), param3=-1.0)]
    for la, lo, h in zip(np.degrees(lat), np.degrees(lon), agl):
        items.append(MissionItem(frame=TERRAIN_FRAME, command=mavlink.MAV_CMD_NAV_WAYPOINT,
                                 x=float(la), y=float(lo), z=round(float(h), 2)))
    # The loiter circle (and the corridor around it) sets the loiter's height.
    gn, ge = float(north[-1]), float(east[-1])
    top = terrain.max_height_near(gn, ge, loiter_radius_m + spec.corridor_m)
    loiter_agl = max(float(agl[-1]), top + spec.floor_m - float(terrain.height(gn, ge)))
    items.append(MissionItem(frame=TERRAIN_FRAME, command=mavlink.MAV_CMD_NAV_LOITER_UNLIM,
                             param3=float(loiter_radius_m), x=float(np.degrees(lat[-1])),
                             y=float(np.degrees(lon[-1])), z=round(loiter_agl, 2)))
    return renumber(items)


def route_plan(trajectory: Trajectory, terrain, home, spacing_m: float = DEFAULT_SPACING,
               loiter_radius_m: float = DEFAULT_LOITER_RADIUS) -> Plan:
    """A QGC `Plan` (fixed wing) of :func:`mission_items`, with ``home`` as its planned home."""
    items = mission_items(trajectory, terrain, home, spacing_m, loiter_radius_m)
    lat, lon, alt = (float(v) for v in home)
    return Plan(items=items, home=(lat, lon, alt), vehicle_type=mavlink.MAV_TYPE_FIXED_WING,
                cruise_speed=float(trajectory.route.spec.speed_m_s))
