"""Waypoint path planner over terrain: the paper's first layer (WPP).

Straight legs join the given points (start, optional intermediate goals, goal); each leg
is cut into pieces of at most ``RouteSpec.max_leg_m``. A waypoint sits at the highest
terrain within ``corridor_m`` of either piece it joins plus ``clearance_m + margin_m``,
so the straight line between consecutive waypoints stays at least that far above every
terrain point of the corridor (squares around dense samples cover it, and each square's
maximum is exact for the bilinear terrain, see `sim.terrain.Terrain.max_height`).
Waypoints are then raised — never lowered — until every piece climbs and sinks within
the spec's rates, planned at `PLAN_SLOPE_FRACTION` of them so the smoother's rounded
corners stay feasible.

Pure functions of a terrain and a `RouteSpec`; nothing is flown or written here.
"""

import math
from dataclasses import dataclass

import numpy as np

from gcs.errors import RouteError
from gcs.route.spec import RouteSpec

__all__ = ["Route", "plan_route", "corridor_profile", "dense_distances", "PLAN_SLOPE_FRACTION"]

# Climb/sink gradients are planned at this fraction of the limits: the RBF smoother
# rounds each corner of the piecewise-linear profile, and near a corner its slope can
# exceed the steeper neighbour's a little.
PLAN_SLOPE_FRACTION = 0.8


@dataclass(frozen=True)
class Route:
    """Planned waypoints (heights in metres up from the terrain datum).

    Attributes
    ----------
    north, east, altitude : ndarray, shape (n,)
        Waypoints (m).
    distance : ndarray, shape (n,)
        Along-track (horizontal) distance of each waypoint from the start (m).
    goals : tuple of int
        Indices of the waypoints that are the given points (first 0, last n − 1).
    terrain_max : ndarray, shape (n − 1,)
        Highest terrain within the corridor of each piece (m).
    spec : RouteSpec
    sample_distance, sample_terrain : ndarray, shape (m,)
        The dense checks: along-track distances at most ``spec.sample_m`` apart (every
        waypoint among them) and the highest terrain within ``spec.corridor_m`` of each.
    """

    north: np.ndarray
    east: np.ndarray
    altitude: np.ndarray
    distance: np.ndarray
    goals: tuple
    terrain_max: np.ndarray
    spec: RouteSpec
    sample_distance: np.ndarray
    sample_terrain: np.ndarray

    @property
    def length(self) -> float:
        """Total along-track length (m)."""
        return float(self.distance[-1])

    def position(self, s):
        """``(north, east)`` (m) at along-track distance ``s`` (m, array or scalar)."""
        s = np.clip(np.asarray(s, dtype=float), 0.0, self.length)
        return np.interp(s, self.distance, self.north), np.interp(s, self.distance, self.east)

    def profile(self, s):
        """Altitude (m) of the straight lines between waypoints at along-track ``s``."""
        return np.interp(np.asarray(s, dtype=float), self.distance, self.altitude)

    def heading(self, s):
        """Track direction (rad, clockwise from north) of the piece holding ``s``."""
        s = np.asarray(s, dtype=float)
        k = np.clip(np.searchsorted(self.distance, s, side="right") - 1, 0, len(self.north) - 2)
        return np.arctan2(self.east[k + 1] - self.east[k], self.north[k + 1] - self.north[k]) % (2 * np.pi)


def _check_terrain(terrain):
    for name in ("north", "east", "height", "max_height_near"):
        if not hasattr(terrain, name):
            raise RouteError(f"terrain must be a sim.terrain.Terrain (no {name!r})", "terrain")


def _inside(terrain, north, east) -> bool:
    return bool(terrain.north[0] <= north <= terrain.north[-1]
                and terrain.east[0] <= east <= terrain.east[-1])


def corridor_profile(terrain, north, east, corridor_m: float) -> np.ndarray:
    """Highest terrain (m) within the square of half-side ``corridor_m`` around each point.

    Exact per square for the bilinear terrain. Squares around points at most
    ``corridor_m`` apart along a line cover the whole strip of half-width ``corridor_m``
    around it, so the maximum over a piece's samples bounds its corridor's terrain.
    """
    north = np.atleast_1d(np.asarray(north, dtype=float))
    east = np.atleast_1d(np.asarray(east, dtype=float))
    return np.array([terrain.max_height_near(float(n), float(e), corridor_m) for n, e in zip(north, east)])


def dense_distances(distance, spacing: float) -> np.ndarray:
    """Along-track samples at most ``spacing`` apart that include every waypoint's distance."""
    parts = [np.array([distance[0]])]
    for a, b in zip(distance[:-1], distance[1:]):
        count = max(1, int(math.ceil((b - a) / spacing - 1e-9)))
        parts.append(np.linspace(a, b, count + 1)[1:])
    return np.concatenate(parts)


def _points(points):
    try:
        pts = np.array(points, dtype=float)
    except (TypeError, ValueError):
        raise RouteError("points must be (north, east) pairs of numbers", "points") from None
    if pts.ndim != 2 or pts.shape[1] != 2 or pts.shape[0] < 2:
        raise RouteError(f"need at least two (north, east) points, got shape {pts.shape}", "points")
    if not np.all(np.isfinite(pts)):
        raise RouteError("points must be finite", "points")
    return pts


def plan_route(terrain, points, spec: RouteSpec = RouteSpec()) -> Route:
    """Plan straight-leg waypoints from ``points[0]`` through ``points[1:-1]`` to ``points[-1]``.

    Parameters
    ----------
    terrain : sim.terrain.Terrain
        Heights (m up) over the local NED area.
    points : sequence of (north, east)
        Start, optional intermediate goals, goal (m, in the terrain's frame).
    spec : RouteSpec

    Returns
    -------
    Route
        Every straight line between consecutive waypoints keeps at least
        ``spec.clearance_m + spec.margin_m`` above the terrain of its corridor, and
        climbs/sinks within ``PLAN_SLOPE_FRACTION`` of the spec's rates at its speed.

    Raises
    ------
    RouteError
        for points outside the terrain or coinciding, and when the route is impossible:
        terrain plus clearance above ``spec.ceiling_m`` (the message names the leg, the
        distance along the route, north/east and by how much). Raising waypoints for the
        rates never lifts one above the highest, so it cannot break the ceiling.
    """
    if not isinstance(spec, RouteSpec):
        raise RouteError(f"must be a RouteSpec, got {type(spec).__name__}", "spec")
    _check_terrain(terrain)
    pts = _points(points)
    for k, (n, e) in enumerate(pts):
        if not _inside(terrain, n, e):
            raise RouteError(f"point {k} (north {n:.1f}, east {e:.1f} m) is outside the terrain area "
                             f"(north {terrain.north[0]:g}..{terrain.north[-1]:g}, "
                             f"east {terrain.east[0]:g}..{terrain.east[-1]:g} m)", "points")
    north, east, goals = [pts[0, 0]], [pts[0, 1]], [0]
    for k in range(len(pts) - 1):
        a, b = pts[k], pts[k + 1]
        length = float(np.hypot(*(b - a)))
        if length < 1.0:
            raise RouteError(f"points {k} and {k + 1} coincide (less than 1 m apart)", "points")
        pieces = max(1, int(math.ceil(length / spec.max_leg_m - 1e-9)))
        for j in range(1, pieces + 1):
            p = a + (j / pieces) * (b - a)
            north.append(p[0])
            east.append(p[1])
        goals.append(len(north) - 1)
    north, east = np.array(north), np.array(east)
    distance = np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(north), np.diff(east)))])
    # The corridor's terrain from dense samples (the same ones the smoother checks against).
    dense = dense_distances(distance, min(spec.sample_m, spec.corridor_m))
    dense_terrain = corridor_profile(terrain, np.interp(dense, distance, north),
                                     np.interp(dense, distance, east), spec.corridor_m)
    piece = np.clip(np.searchsorted(distance, dense, side="right") - 1, 0, len(north) - 2)
    tmax = np.full(len(north) - 1, -np.inf)
    np.maximum.at(tmax, piece, dense_terrain)
    # A waypoint sample closes the piece before it too.
    at_wp = np.isin(dense, distance[1:-1])
    np.maximum.at(tmax, piece[at_wp] - 1, dense_terrain[at_wp])
    floor = spec.floor_m
    need = tmax + floor
    worst = int(np.argmax(need - spec.ceiling_m))
    if need[worst] > spec.ceiling_m:
        leg = int(np.searchsorted(goals, worst, side="right"))  # 1-based leg between goals
        mid_s = 0.5 * (distance[worst] + distance[worst + 1])
        raise RouteError(
            f"route impossible: terrain {tmax[worst]:.1f} m + clearance {spec.clearance_m:g} m "
            f"+ margin {spec.margin_m:g} m = {need[worst]:.1f} m exceeds the ceiling "
            f"{spec.ceiling_m:g} m by {need[worst] - spec.ceiling_m:.1f} m on leg {leg} at "
            f"{distance[worst]:.0f}..{distance[worst + 1]:.0f} m along the route "
            f"(around north {np.interp(mid_s, distance, north):.0f}, "
            f"east {np.interp(mid_s, distance, east):.0f} m)")
    altitude = np.empty(len(north))
    altitude[0], altitude[-1] = need[0], need[-1]
    altitude[1:-1] = np.maximum(need[:-1], need[1:])
    altitude = _raise_for_rates(altitude, np.diff(distance), PLAN_SLOPE_FRACTION * spec.climb_slope,
                                PLAN_SLOPE_FRACTION * spec.descent_slope)
    return Route(north=north, east=east, altitude=altitude, distance=distance, goals=tuple(goals),
                 terrain_max=tmax, spec=spec,
                 sample_distance=dense, sample_terrain=dense_terrain)


def _raise_for_rates(altitude, lengths, climb_slope, descent_slope):
    """Raise waypoints until every piece climbs ≤ ``climb_slope`` and sinks ≤ ``descent_slope``.

    A backward pass lifts a waypoint that the next one is too far above (a climb too
    steep); a forward pass lifts one too far below its predecessor (a descent too steep).
    Lifting only ever eases the other constraint, so one pass each suffices.
    """
    h = altitude.copy()
    for i in range(len(h) - 2, -1, -1):
        h[i] = max(h[i], h[i + 1] - climb_slope * lengths[i])
    for i in range(1, len(h)):
        h[i] = max(h[i], h[i - 1] - descent_slope * lengths[i - 1])
    return h
