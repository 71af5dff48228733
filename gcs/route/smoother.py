"""Dynamic trajectory smoother: the paper's second layer (DTS).

The altitude through the planned waypoints is interpolated against along-track distance
by a radial-basis function (`scipy.interpolate.RBFInterpolator`, the paper's method; the
default ``cubic`` kernel with its linear tail is, in one dimension, the natural cubic
spline: the interpolant of least curvature). The result is then checked on the
planner's dense samples:

* never below the floor (the corridor's terrain plus ``clearance_m + margin_m``);
* climbing and sinking within ``RouteSpec.max_climb_m_s``/``max_descent_m_s`` at
  ``speed_m_s`` — themselves checked against what the airframe trims at that speed
  (`gcs.route.performance`).

An interpolant overshoots between waypoints where the profile bends sharply. Clipping
it would put corners back, so the smoother instead adds a support point at the worst
sample of each violating stretch, taken from the planner's straight-line profile (which
meets both checks by construction), and interpolates again, until nothing is violated.

The output is a time-parameterised `Trajectory` flown at constant airspeed: the time
along the ground track follows ``dt = sqrt(ds² + dh²) / V``.
"""

from dataclasses import dataclass

import numpy as np
from scipy.interpolate import RBFInterpolator

from gcs.errors import RouteError
from gcs.route.performance import check_rates
from gcs.route.planner import Route

__all__ = ["Trajectory", "TrajectorySample", "smooth_route", "clearance", "MAX_ITERATIONS"]

MAX_ITERATIONS = 200     # support-point rounds before giving up
_FLOOR_TOL = 1e-6        # m: a sample this close to the floor counts as on it
_SLOPE_TOL = 1e-9
_KERNELS = ("cubic", "thin_plate_spline", "quintic", "linear")


@dataclass(frozen=True)
class TrajectorySample:
    """The reference at given times (each field a float or an array like ``t``)."""

    t: object
    distance: object
    north: object
    east: object
    altitude: object
    heading: object
    speed: object
    climb_rate: object


@dataclass(frozen=True)
class Trajectory:
    """A time-parameterised, feasible reference through a route's waypoints.

    Attributes
    ----------
    t : ndarray, shape (m,)
        Time from the start (s), increasing.
    distance : ndarray
        Along-track (horizontal) distance (m).
    north, east, altitude : ndarray
        Position (m; altitude up from the terrain datum).
    heading : ndarray
        Track direction (rad, clockwise from north, 0..2π).
    speed : ndarray
        Airspeed along the path (m/s, the route's ``speed_m_s``).
    climb_rate : ndarray
        dh/dt (m/s).
    floor : ndarray
        The corridor's terrain plus ``clearance_m + margin_m`` at each sample (m).
    support_distance, support_altitude : ndarray
        The RBF's support points: the waypoints and those the smoother added.
    route : Route
    """

    t: np.ndarray
    distance: np.ndarray
    north: np.ndarray
    east: np.ndarray
    altitude: np.ndarray
    heading: np.ndarray
    speed: np.ndarray
    climb_rate: np.ndarray
    floor: np.ndarray
    support_distance: np.ndarray
    support_altitude: np.ndarray
    route: Route

    @property
    def duration(self) -> float:
        return float(self.t[-1])

    def sample(self, t) -> TrajectorySample:
        """The reference at time(s) ``t`` (s), linear between samples; held beyond the ends."""
        t = np.clip(np.asarray(t, dtype=float), self.t[0], self.t[-1])
        interp = lambda y: np.interp(t, self.t, y)  # noqa: E731 - local shorthand
        heading = np.interp(t, self.t, np.unwrap(self.heading)) % (2.0 * np.pi)
        return TrajectorySample(t=t, distance=interp(self.distance), north=interp(self.north),
                                east=interp(self.east), altitude=interp(self.altitude),
                                heading=heading, speed=interp(self.speed),
                                climb_rate=interp(self.climb_rate))

    def altitude_at(self, distance):
        """Reference altitude (m) at along-track ``distance`` (m)."""
        return np.interp(np.asarray(distance, dtype=float), self.distance, self.altitude)


def _interpolant(s, h, kernel, scale):
    # Polyharmonic kernels are scale-free: distances in route lengths only help conditioning.
    rbf = RBFInterpolator(s[:, None] / scale, h, kernel=kernel)
    return lambda x: rbf(x[:, None] / scale)


def _violations(h, floor, ds, climb_slope, descent_slope):
    """Per-sample badness (0 where fine) and which check it fails."""
    deficit = np.maximum(0.0, floor - h - _FLOOR_TOL)
    slope = np.diff(h) / ds
    excess = np.maximum(0.0, np.maximum(slope - climb_slope, -slope - descent_slope) - _SLOPE_TOL)
    # A slope violation belongs to both ends of its interval; metres over one interval.
    per_sample = np.zeros_like(h)
    per_sample[:-1] = np.maximum(per_sample[:-1], excess * ds)
    per_sample[1:] = np.maximum(per_sample[1:], excess * ds)
    return deficit, per_sample


def _worst_of_runs(bad, score):
    """Index of the worst sample of each contiguous run where ``bad`` holds."""
    idx = np.flatnonzero(bad)
    if idx.size == 0:
        return idx
    breaks = np.flatnonzero(np.diff(idx) > 1) + 1
    return np.array([run[np.argmax(score[run])] for run in np.split(idx, breaks)])


def smooth_route(route: Route, kernel: str = "cubic") -> Trajectory:
    """Smooth ``route``'s altitude profile into a feasible, timed `Trajectory`.

    Parameters
    ----------
    route : Route
        From `gcs.route.planner.plan_route`.
    kernel : str
        RBF kernel (``cubic`` default; ``thin_plate_spline``, ``quintic``, ``linear``).

    Returns
    -------
    Trajectory
        On every dense sample: altitude ≥ the floor, climb ≤ ``max_climb_m_s`` and sink
        ≤ ``max_descent_m_s`` at ``speed_m_s``.

    Raises
    ------
    RouteError
        if the spec's rates exceed the airframe's (``RouteSpec.max_climb_m_s`` …), the
        kernel is unknown, or the support points do not converge.
    """
    if not isinstance(route, Route):
        raise RouteError(f"must be a Route from plan_route, got {type(route).__name__}", "route")
    if kernel not in _KERNELS:
        raise RouteError(f"unknown kernel {kernel!r}; choose one of {', '.join(_KERNELS)}", "kernel")
    spec = route.spec
    check_rates(spec)
    s = route.sample_distance
    floor = route.sample_terrain + spec.floor_m
    line = route.profile(s)
    ds = np.diff(s)
    scale = max(route.length, 1.0)
    support = {float(d): float(h) for d, h in zip(route.distance, route.altitude)}
    for _ in range(MAX_ITERATIONS):
        keys = np.array(sorted(support))
        h = _interpolant(keys, np.array([support[k] for k in keys]), kernel, scale)(s)
        deficit, steep = _violations(h, floor, ds, spec.climb_slope, spec.descent_slope)
        bad = (deficit > 0.0) | (steep > 0.0)
        if not bad.any():
            break
        # A support sample already sits on the line: the new point goes to its neighbour.
        fresh = bad & ~np.isin(s, keys)
        for i in _worst_of_runs(fresh, np.maximum(deficit, steep)):
            support[float(s[i])] = float(line[i])
    else:
        raise RouteError(f"the smoothed profile did not meet the floor and rate limits after "
                         f"{MAX_ITERATIONS} rounds of support points", "route")
    north, east = route.position(s)
    dh = np.diff(h)
    dt = np.sqrt(ds ** 2 + dh ** 2) / spec.speed_m_s
    t = np.concatenate([[0.0], np.cumsum(dt)])
    climb = np.empty_like(h)
    climb[:-1] = dh / dt
    climb[-1] = climb[-2] if len(climb) > 1 else 0.0
    keys = np.array(sorted(support))
    return Trajectory(t=t, distance=s, north=north, east=east, altitude=h,
                      heading=np.asarray(route.heading(s), dtype=float),
                      speed=np.full_like(h, spec.speed_m_s), climb_rate=climb, floor=floor,
                      support_distance=keys, support_altitude=np.array([support[k] for k in keys]),
                      route=route)


def clearance(track, terrain) -> np.ndarray:
    """Height above the terrain directly below (m) of a trajectory or a flown track.

    Parameters
    ----------
    track : Trajectory, or (north, east, altitude) arrays of one shape
        Altitude up from the terrain datum; any shape (e.g. runs × samples of a batch).
    terrain : sim.terrain.Terrain

    Returns
    -------
    ndarray, the shape of ``north``
    """
    if isinstance(track, Trajectory):
        north, east, altitude = track.north, track.east, track.altitude
    else:
        try:
            north, east, altitude = (np.asarray(a, dtype=float) for a in track)
        except (TypeError, ValueError):
            raise RouteError("track must be a Trajectory or (north, east, altitude) arrays", "track") from None
    if not (np.shape(north) == np.shape(east) == np.shape(altitude)):
        raise RouteError(f"north, east, altitude shapes differ: {np.shape(north)}, {np.shape(east)}, "
                         f"{np.shape(altitude)}", "track")
    return np.asarray(altitude, dtype=float) - terrain.height(north, east)
